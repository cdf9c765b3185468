"""Energy along unforced rollouts: conserved without damping, dissipated with it.

For u = 0 the power balance reads dH/dt = -d(z) = -qdot^T D qdot <= 0, so H is constant
when D = 0 and non-increasing when D is PSD.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from phbench import PortHamiltonian
from phbench.backend import time_grid
from phbench.simulate import sample_initial_states

BATCH = 8
MakePH = Callable[..., PortHamiltonian]
Simulate = Callable[..., Any]


@pytest.mark.slow  # 10 s at dt = 1e-3: 40,000 field evaluations; ~40 s of CPU on torch
@pytest.mark.parametrize(
    ("system", "parameters"),
    [("planar", {}), ("two_link", {"friction1": 0.0, "friction2": 0.0})],
    ids=["planar", "two_link-frictionless"],
)
def test_energy_is_conserved_without_damping_or_input(
    make_ph: MakePH,
    simulate: Simulate,
    backend_name: str,
    system: str,
    parameters: dict[str, float],
) -> None:
    """D = 0, u = 0: rk4 (dt = 1e-3, float64) keeps max_t |H(t) - H(0)| / |H(0)| < 1e-6 over
    10 s, from swing-up initial states."""
    ph = make_ph(system, backend_name, **parameters)
    backend = ph.backend
    z0 = sample_initial_states(ph, ph.system.task("swingup"), BATCH, seed=0)
    u = backend.asarray(np.zeros((BATCH, ph.m)))
    ts = time_grid(10.0, 1e-3)
    traj = simulate(ph, ts, z0, u)
    energy = backend.to_numpy(ph.hamiltonian(traj.reshape(-1, 2 * ph.n))).reshape(len(ts), BATCH)
    drift = np.max(np.abs(energy - energy[0]), axis=0) / np.abs(energy[0])
    assert np.max(drift) < 1e-6, f"relative energy drift per trajectory: {drift}"


def test_energy_decreases_with_damping(
    make_ph: MakePH, simulate: Simulate, backend_name: str
) -> None:
    """Torsional pendulum, default d = 0.01, u = 0: H(t_k+1) <= H(t_k) up to rk4 error, and
    the energy lost equals the dissipated work, H(0) - H(T) = int_0^T d(z(t)) dt."""
    ph = make_ph("torsional", backend_name)
    backend = ph.backend
    z0 = sample_initial_states(ph, ph.system.task("swingup"), BATCH, seed=1)
    u = backend.asarray(np.zeros((BATCH, ph.m)))
    ts = time_grid(10.0, 1e-2)
    flat = simulate(ph, ts, z0, u).reshape(-1, 2 * ph.n)
    energy = backend.to_numpy(ph.hamiltonian(flat)).reshape(len(ts), BATCH)
    dissipation = backend.to_numpy(ph.natural_dissipation(flat)).reshape(len(ts), BATCH)

    # rk4's energy error per step of 1e-2 s is below 1e-9 max|H| (~4e-10 max|H| without
    # damping); the trapezoid rule integrates d to ~1e-5 relative.
    increase = np.diff(energy, axis=0)
    assert np.max(increase) <= 1e-9 * np.max(np.abs(energy)), np.max(increase)
    lost = energy[0] - energy[-1]
    dissipated = np.trapezoid(dissipation, ts, axis=0)
    assert np.all(lost > 0.0)
    np.testing.assert_allclose(lost, dissipated, rtol=1e-4)
