"""The backends' integrators: rk4's order, dopri5's accuracy, adjoint gradients, dtypes.

The plant is the torsional pendulum (gravity, spring and damping) under a constant nonzero
input, from swing-up initial states, in float64 unless said otherwise.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from phbench import PhbenchError, PortHamiltonian
from phbench.backend import time_grid
from phbench.simulate import constant_input_rollout, sample_initial_states

BATCH = 4
HORIZON = 1.0
#: Report times of the dopri5 solutions.
TS = np.linspace(0.0, HORIZON, 11)
MakePH = Callable[..., PortHamiltonian]
Simulate = Callable[..., Any]


@dataclass(frozen=True)
class Problem:
    """One initial-value problem on one backend, with its dopri5 solution at TS."""

    ph: PortHamiltonian
    z0: Any
    u: Any
    dopri5: np.ndarray


def problem_on(ph: PortHamiltonian) -> tuple[Any, Any]:
    """z0 from the swing-up distribution and constant u ~ U(-2, 2)."""
    z0 = sample_initial_states(ph, ph.system.task("swingup"), BATCH, seed=11)
    u = ph.backend.asarray(np.random.default_rng(12).uniform(-2.0, 2.0, size=(BATCH, ph.m)))
    return z0, u


@pytest.fixture(scope="module", params=["torch", "jax"])
def problem(request: pytest.FixtureRequest, make_ph: MakePH, simulate: Simulate) -> Problem:
    """The torsional problem on each backend, with its dopri5 (rtol = atol = 1e-12) solution."""
    ph = make_ph("torsional", request.param)
    z0, u = problem_on(ph)
    dopri5 = simulate(ph, TS, z0, u, method="dopri5", rtol=1e-12, atol=1e-12)
    return Problem(ph, z0, u, ph.backend.to_numpy(dopri5))


def test_rk4_is_fourth_order(problem: Problem, simulate: Simulate) -> None:
    """Halving dt divides the rk4 error at t = 1 s by 2^4 = 16 (between 14 and 18)."""
    ph = problem.ph
    errors = []
    for dt in (0.02, 0.01):
        final = ph.backend.to_numpy(simulate(ph, time_grid(HORIZON, dt), problem.z0, problem.u)[-1])
        errors.append(np.max(np.abs(final - problem.dopri5[-1])))
    ratio = errors[0] / errors[1]
    assert 14.0 < ratio < 18.0, f"errors {errors}, ratio {ratio:.2f}"


def test_dopri5_matches_scipy(problem: Problem) -> None:
    """The backend's dopri5 (rtol = atol = 1e-12) matches scipy's DOP853 on the same vector
    field at every report time to 1e-9."""
    ph = problem.ph
    backend = ph.backend
    field = backend.jit(ph.dynamics)
    shape = (BATCH, 2 * ph.n)

    def numpy_field(t: float, z: np.ndarray) -> np.ndarray:
        return backend.to_numpy(field(backend.asarray(z.reshape(shape)), problem.u)).ravel()

    z0 = backend.to_numpy(problem.z0).ravel()
    solution = solve_ivp(
        numpy_field, (0.0, HORIZON), z0, method="DOP853", t_eval=TS, rtol=1e-12, atol=1e-12
    )
    assert solution.success, solution.message
    reference = solution.y.T.reshape(len(TS), *shape)
    error = np.max(np.abs(problem.dopri5 - reference))
    assert error < 1e-9, f"max |dopri5 - DOP853| = {error:.3g}"


def final_state_gradient(problem: Problem, adjoint: bool) -> np.ndarray:
    """dL/dz0 for L = sum z(T)^2 of the rk4 rollout (dt = 0.01), by backend.value_and_grad."""
    backend = problem.ph.backend
    rollout = constant_input_rollout(problem.ph, time_grid(HORIZON, 0.01), adjoint=adjoint)

    def loss(z0: Any) -> Any:
        return (rollout(z0, problem.u)[-1] ** 2).sum()

    _, gradient = backend.jit(lambda z0: backend.value_and_grad(loss, z0))(problem.z0)
    return backend.to_numpy(gradient)


def test_adjoint_gradient_matches_backprop(problem: Problem) -> None:
    """The continuous adjoint (backsolve, its adjoint ODE stepped back by the same rk4 grid)
    gives the gradient of backpropagation through the solver to 1e-6 relative: they differ
    by the O(dt^4) discretisation of the adjoint ODE (~5e-10 here)."""
    direct = final_state_gradient(problem, adjoint=False)
    adjoint = final_state_gradient(problem, adjoint=True)
    difference = np.max(np.abs(adjoint - direct)) / np.max(np.abs(direct))
    assert difference < 1e-6, f"relative difference {difference:.3g}"


def test_unknown_method_is_rejected(make_ph: MakePH, backend_name: str) -> None:
    """odeint accepts only rk4 and dopri5."""
    ph = make_ph("torsional", backend_name)
    z0, u = problem_on(ph)
    with pytest.raises(PhbenchError, match="euler"):
        ph.backend.odeint(lambda t, z, u: ph.dynamics(z, u), z0, TS, args=u, method="euler")


def test_float32_backend_computes_in_float32(
    make_ph: MakePH, simulate: Simulate, backend_name: str
) -> None:
    """A float32 backend's states, rollouts, energies and gradients are all float32."""
    ph = make_ph("torsional", backend_name, dtype="float32")
    backend = ph.backend
    z0, u = problem_on(ph)
    traj = simulate(ph, time_grid(HORIZON, 0.1), z0, u)
    values = {
        "z0": z0,
        "trajectory": traj,
        "H": ph.hamiltonian(z0),
        "grad H": ph.grad_hamiltonian(z0),
        "f": ph.dynamics(z0, u),
    }
    for name, value in values.items():
        assert backend.to_numpy(value).dtype == np.float32, name
