"""torch and jax integrate the same plant to the same trajectory and the same gradients.

Both backends' rk4 is Kutta's 3/8 rule on the same grid, so from the same z0 and u the
trajectories differ only by floating-point rounding: relative difference
max|z_torch - z_jax| / max|z_jax| below 1e-9 in float64 and 1e-4 in float32.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from phbench import PortHamiltonian
from phbench.backend import time_grid
from phbench.simulate import constant_input_rollout, sample_initial_states

BATCH = 8
SYSTEMS = ["planar", "torsional", "two_link"]
#: 1 s at dt = 0.01: short enough that the chaotic two-link does not amplify float32
#: rounding (~1e-7 per step) past 1e-4 within the horizon.
TS = time_grid(1.0, 1e-2)
TOLERANCE = {"float32": 1e-4, "float64": 1e-9}
MakePH = Callable[..., PortHamiltonian]


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max|a - b| / max|a|."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(a)))


def inputs(ph: PortHamiltonian) -> Any:
    """The same constant inputs u ~ U(-2, 2), shape (BATCH, m), on every backend."""
    return ph.backend.asarray(np.random.default_rng(5).uniform(-2.0, 2.0, size=(BATCH, ph.m)))


def initial_states(ph: PortHamiltonian) -> Any:
    """The same BATCH states from the swing-up distribution on every backend and dtype."""
    return sample_initial_states(ph, ph.system.task("swingup"), BATCH, seed=2)


def final_state_loss_and_gradient(ph: PortHamiltonian) -> tuple[float, np.ndarray]:
    """L = sum z(T)^2 of the rk4 rollout and dL/dz0 (BATCH, 2n) by backend.value_and_grad."""
    backend = ph.backend
    u = inputs(ph)

    def field(t: Any, z: Any, u: Any) -> Any:
        return ph.dynamics(z, u)

    def loss(z0: Any) -> Any:
        return (backend.odeint(field, z0, TS, args=u)[-1] ** 2).sum()

    value, gradient = backend.jit(lambda z0: backend.value_and_grad(loss, z0))(initial_states(ph))
    return float(backend.to_numpy(value)), backend.to_numpy(gradient)


@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("system", SYSTEMS)
def test_trajectories_agree(make_ph: MakePH, system: str, dtype: str) -> None:
    """Same plant, z0 and u: the torch and jax rk4 rollouts agree."""
    torch_ph, jax_ph = (make_ph(system, name, dtype=dtype) for name in ("torch", "jax"))
    torch_traj, jax_traj = (
        ph.backend.to_numpy(constant_input_rollout(ph, TS)(initial_states(ph), inputs(ph)))
        for ph in (torch_ph, jax_ph)
    )
    assert torch_traj.shape == jax_traj.shape == (len(TS), BATCH, 2 * jax_ph.n)
    assert torch_traj.dtype == jax_traj.dtype == np.dtype(dtype)
    difference = relative_difference(jax_traj, torch_traj)
    assert difference < TOLERANCE[dtype], f"relative difference {difference:.3g}"


@pytest.mark.parametrize("system", SYSTEMS)
def test_gradients_agree(make_ph: MakePH, system: str) -> None:
    """dL/dz0 for L = sum z(T)^2 through the rk4 rollout agrees to 1e-7 (float64)."""
    torch_value, torch_grad = final_state_loss_and_gradient(make_ph(system, "torch"))
    jax_value, jax_grad = final_state_loss_and_gradient(make_ph(system, "jax"))
    assert torch_grad.shape == jax_grad.shape
    assert abs(torch_value - jax_value) <= 1e-9 * abs(jax_value)
    difference = relative_difference(jax_grad, torch_grad)
    assert difference < 1e-7, f"relative gradient difference {difference:.3g}"
