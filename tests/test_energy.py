"""Energy along unforced rollouts with damping: dissipated, and exactly as much as d says.

For u = 0 the power balance reads dH/dt = -d(z) = -qdot^T D qdot <= 0. Conservation with
D = 0 is a contract check run on every system and backend
(``test_energy_conservation[<system>-<backend>]``, ``phbench.testing``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd
import pytest

from phbench import PortHamiltonian
from phbench.backend import time_grid
from phbench.testing.system_checks import energies, rollout, task_states

MakePH = Callable[..., PortHamiltonian]


def test_energy_decreases_with_damping(make_ph: MakePH, backend_name: str) -> None:
    """Torsional pendulum, default d = 0.01, u = 0: H(t_k+1) <= H(t_k) up to rk4 error, and
    the energy lost equals the dissipated work, H(0) - H(T) = int_0^T d(z(t)) dt."""
    ph = make_ph("torsional", backend_name)
    z0 = task_states(ph, per_task=4, seed=1)
    ts = time_grid(10.0, 1e-2)
    traj = rollout(ph, ts, z0, np.zeros((len(z0), ph.m)))
    energy = energies(ph, traj)
    with ph.backend.no_graph():
        flat = ph.backend.asarray(traj.reshape(-1, 2 * ph.n))
        dissipation = ph.backend.to_numpy(ph.natural_dissipation(flat)).reshape(energy.shape)

    # rk4's energy error per step of 1e-2 s is below 1e-9 max|H| (~4e-10 max|H| without
    # damping); the trapezoid rule integrates d to ~1e-5 relative.
    increase = np.diff(energy, axis=0)
    assert np.max(increase) <= 1e-9 * np.max(np.abs(energy)), np.max(increase)
    lost = energy[0] - energy[-1]
    dissipated = np.trapezoid(dissipation, ts, axis=0)
    assert np.all(lost > 0.0)
    np.testing.assert_allclose(lost, dissipated, rtol=1e-4)


def test_energy_drift_is_relative_to_the_largest_energy_not_to_h0() -> None:
    """From rest at H(0) ~ 0 a constant input's work is no drift of 1e12: the change is
    measured against max |H(t)|, so the ratio stays in [0, 2]; the absolute change is kept."""
    from phbench.experiments.simulate import episode_table

    times = 5
    energies = {0: [1e-12, 0.5, 1.0, 2.0, 3.0], 1: [4.0, 4.0, 3.9, 4.0, 4.0]}
    rows = [
        {"trajectory": k, "t": 0.1 * i, "q1": 0.0, "p1": 0.0, "H": h}
        for k, values in energies.items()
        for i, h in zip(range(times), values, strict=True)
    ]
    table = episode_table(pd.DataFrame(rows), n=1).set_index("trajectory")
    assert table.loc[0, "max_abs_energy_change"] == pytest.approx(3.0)
    assert table.loc[0, "energy_drift"] == pytest.approx(1.0)  # 3 J gained, 3 J reached
    assert table.loc[1, "energy_drift"] == pytest.approx(0.1 / 4.0)
    assert (table["energy_drift"] <= 2.0).all()
