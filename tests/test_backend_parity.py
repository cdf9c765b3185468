"""torch and jax integrate the same plant to the same trajectory and the same gradients.

Both backends' rk4 is Kutta's 3/8 rule on the same grid, so from the same z0 and u the
trajectories differ only by floating-point rounding. In float64 the contract kit checks
every system (``test_backend_parity[<system>]``, relative difference below 1e-10); here the
same rollouts in float32 agree to 1e-4, and gradients through them to 1e-7 (float64).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from phbench import PortHamiltonian
from phbench.backend import time_grid
from phbench.testing.system_checks import parity_rollouts, relative_difference, task_states

SYSTEMS = ["planar", "torsional", "two_link"]
#: 1 s at dt = 0.01: short enough that the chaotic two-link does not amplify float32
#: rounding (~1e-7 per step) past 1e-4 within the horizon.
TS = time_grid(1.0, 1e-2)
MakePH = Callable[..., PortHamiltonian]


@pytest.mark.parametrize("system", SYSTEMS)
def test_float32_trajectories_agree(make_ph: MakePH, system: str) -> None:
    """Same plant, z0 and u in float32: the torch and jax rk4 rollouts agree to 1e-4."""
    phs = [make_ph(system, name, dtype="float32") for name in ("torch", "jax")]
    torch_traj, jax_traj = parity_rollouts(phs, TS)
    assert torch_traj.shape == jax_traj.shape == (len(TS), 8, 2 * phs[0].n)
    assert torch_traj.dtype == jax_traj.dtype == np.dtype("float32")
    difference = relative_difference(jax_traj, torch_traj)
    assert difference < 1e-4, f"relative difference {difference:.3g}"


def final_state_loss_and_gradient(ph: PortHamiltonian) -> tuple[float, np.ndarray]:
    """L = sum z(T)^2 of the rk4 rollout and dL/dz0 (8, 2n) by backend.value_and_grad."""
    backend = ph.backend
    z0 = task_states(ph, per_task=4, seed=2)
    u = backend.asarray(np.random.default_rng(5).uniform(-2.0, 2.0, size=(len(z0), ph.m)))

    def field(t: Any, z: Any, u: Any) -> Any:
        return ph.dynamics(z, u)

    def loss(z0: Any) -> Any:
        return (backend.odeint(field, z0, TS, args=u)[-1] ** 2).sum()

    value, gradient = backend.jit(lambda z: backend.value_and_grad(loss, z))(backend.asarray(z0))
    return float(backend.to_numpy(value)), backend.to_numpy(gradient)


@pytest.mark.parametrize("system", SYSTEMS)
def test_gradients_agree(make_ph: MakePH, system: str) -> None:
    """dL/dz0 for L = sum z(T)^2 through the rk4 rollout agrees to 1e-7 (float64)."""
    torch_value, torch_grad = final_state_loss_and_gradient(make_ph(system, "torch"))
    jax_value, jax_grad = final_state_loss_and_gradient(make_ph(system, "jax"))
    assert torch_grad.shape == jax_grad.shape
    assert abs(torch_value - jax_value) <= 1e-9 * abs(jax_value)
    difference = relative_difference(jax_grad, torch_grad)
    assert difference < 1e-7, f"relative gradient difference {difference:.3g}"
