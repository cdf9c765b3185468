"""Energy along unforced rollouts with damping: dissipated, and exactly as much as d says.

For u = 0 the power balance reads dH/dt = -d(z) = -qdot^T D qdot <= 0. Conservation with
D = 0 is a contract check run on every system and backend
(``test_energy_conservation[<system>-<backend>]``, ``phbench.testing``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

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
