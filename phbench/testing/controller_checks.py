"""The contract of a controller plugin on one plant and backend, in float64.

For states z (B, 2n) and a scalar time t (s), a controller gives parameters (a nested
dict/list of numpy arrays from a seeded generator), u(t, z) (B, m) and, when passive,
H_d(z) (B,) in J. The checks:

- ``check_shapes``: the declaration (``name`` and the boolean traits ``passive``,
  ``injects_damping``, ``gain_parameters``, ``needs_full_actuation``), finite float
  parameters (exactly {log_kp (n,), log_kd (m,)} with ``gain_parameters``), u of shape
  (B, m), H_d of shape (B,) when passive and K(t, z) of shape
  (B, m, m) with a positive semidefinite symmetric part when it injects damping, all finite;
- ``check_determinism``: the same seed gives the same parameters, the same inputs the same u;
- ``check_closed_loop``: with randomised parameters on the plant with drawn parameters, the
  closed-loop field f(z, u(t, z)) is finite, and for a passive controller
  dH_d/dt = grad H_d . f <= 0 (Lemma 1) and ``desired_energy_rate`` equals grad H_d . f.

A controller that does not apply to the plant (its ``refusal``, e.g. it needs m = n, or
its ``init_params`` raises ``PhbenchError``) makes the case ``NotApplicableError``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from phbench.controller import Controller, ControllerSettings
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.nn import flatten_tree
from phbench.system import Task
from phbench.testing.failures import ContractError, NotApplicableError, state
from phbench.testing.sampling import ordered_tasks, perturbed, states

TIMES = (0.0, 1.5)  # s, the times at which u(t, z) is evaluated
TRAITS = ("passive", "injects_damping", "gain_parameters", "needs_full_actuation")
PASSIVITY_TOLERANCE = 1e-9  # dH_d/dt <= tol (1 + sum_i |dH_d/dz_i f_i|)
RATE_TOLERANCE = 1e-8  # |desired_energy_rate - grad H_d . f| <= tol (1 + sum_i |...|)


def initial_parameters(
    controller: Controller, ph: PortHamiltonian, task: Task, seed: int = 0
) -> Any:
    """``init_params`` from ``default_rng(seed)``; a PhbenchError means not applicable."""
    try:
        return controller.init_params(np.random.default_rng(seed), ph, task)
    except PhbenchError as error:
        raise NotApplicableError(str(error)) from None


def _inputs(
    controller: Controller, t: float, z: Any, params: Any, ph: PortHamiltonian, task: Task
) -> np.ndarray:
    t_array = ph.backend.asarray(t)
    return ph.backend.to_numpy(controller.control(t_array, z, params, ph, task))


def check_shapes(factory: type[Controller], ph: PortHamiltonian) -> None:
    """Declaration, parameter leaves, u (B, m) and H_d (B,) at the sampled states."""
    if not (isinstance(factory, type) and issubclass(factory, Controller)):
        raise ContractError(f"{factory!r} is not a subclass of phbench.Controller")
    for trait in TRAITS:
        if not isinstance(getattr(factory, trait, None), bool):
            raise ContractError(f"the class attribute {trait} must be True or False")
    if factory.injects_damping and not factory.passive:
        raise ContractError("injects_damping needs passive = True (K acts on the passive output)")
    controller = factory(ControllerSettings())
    z = states(ph)
    batch = z.shape[0]
    with ph.backend.no_graph():
        for task in ordered_tasks(ph.system):
            tree = initial_parameters(controller, ph, task)
            for path, leaf in flatten_tree(tree).items():
                if leaf.dtype.kind != "f" or not np.all(np.isfinite(leaf)):
                    raise ContractError(
                        f"task {task.name!r}: parameter {path!r} is not a finite float array "
                        f"(dtype {leaf.dtype})"
                    )
            if factory.gain_parameters:
                check_gain_tree(tree, ph, task)
            params = ph.backend.parameters(tree)
            outputs = [("u(t, z)", _inputs(controller, TIMES[-1], z, params, ph, task))]
            shapes = [(batch, ph.m)]
            if factory.passive:
                energy = controller.desired_energy(z, params, ph, task)
                outputs.append(("H_d(z)", ph.backend.to_numpy(energy)))
                shapes.append((batch,))
            if factory.injects_damping:
                gains = controller.injected_damping(
                    ph.backend.asarray(TIMES[-1]), z, params, ph, task
                )
                outputs.append(("K(t, z)", ph.backend.to_numpy(gains)))
                shapes.append((batch, ph.m, ph.m))
            for (name, value), shape in zip(outputs, shapes, strict=True):
                if value.shape != shape:
                    raise ContractError(
                        f"task {task.name!r}: {name} has shape {value.shape} for z of shape "
                        f"{tuple(z.shape)}, expected {shape}"
                    )
                bad = ~np.isfinite(value.reshape(batch, -1)).all(axis=1)
                if bad.any():
                    worst = state(ph.backend.to_numpy(z)[np.argmax(bad)], ph.n)
                    raise ContractError(f"task {task.name!r}: {name} is not finite at {worst}")
            if factory.injects_damping:
                check_damping_semidefinite(outputs[-1][1], ph, z, task)


def check_gain_tree(tree: Any, ph: PortHamiltonian, task: Task) -> None:
    """``gain_parameters``: the parameters are exactly {log_kp (n,), log_kd (m,)}, the tree
    the gain grid of a sweep fills in."""
    expected = {"log_kp": (ph.n,), "log_kd": (ph.m,)}
    found = {path: leaf.shape for path, leaf in flatten_tree(tree).items()}
    if found != expected:
        raise ContractError(
            f"task {task.name!r}: gain_parameters is True, so the parameters must be "
            f"{expected}, got {found}"
        )


def check_damping_semidefinite(gains: np.ndarray, ph: PortHamiltonian, z: Any, task: Task) -> None:
    """The injected damping's symmetric part (K + K^T) / 2 is positive semidefinite (up to
    ``PASSIVITY_TOLERANCE`` relative to its largest entry): K removes energy."""
    symmetric = 0.5 * (gains + np.swapaxes(gains, -1, -2))
    smallest = np.linalg.eigvalsh(symmetric)[:, 0]
    tolerance = PASSIVITY_TOLERANCE * (1 + np.abs(symmetric).max())
    if smallest.min() < -tolerance:
        worst = state(ph.backend.to_numpy(z)[np.argmin(smallest)], ph.n)
        raise ContractError(
            f"task {task.name!r}: K(t, z) has eigenvalue {smallest.min():.3g} < 0 at {worst}"
        )


def check_determinism(factory: type[Controller], ph: PortHamiltonian) -> None:
    """Two controllers seeded alike give equal parameters; two calls of u give equal u."""
    z = states(ph)
    with ph.backend.no_graph():
        for task in ordered_tasks(ph.system):
            first, second = (
                flatten_tree(initial_parameters(factory(ControllerSettings()), ph, task, seed=3))
                for _ in range(2)
            )
            if first.keys() != second.keys():
                raise ContractError(f"task {task.name!r}: init_params gives another tree")
            for path, leaf in first.items():
                if not np.array_equal(leaf, second[path]):
                    raise ContractError(
                        f"task {task.name!r}: init_params with seed 3 gives different values "
                        f"of {path!r} on two calls"
                    )
            controller = factory(ControllerSettings())
            params = ph.backend.parameters(initial_parameters(controller, ph, task, seed=3))
            once, again = (_inputs(controller, TIMES[-1], z, params, ph, task) for _ in range(2))
            if not np.array_equal(once, again, equal_nan=True):
                worst = int(np.argmax(np.abs(once - again).max(axis=1)))
                raise ContractError(
                    f"task {task.name!r}: u(t, z) changes between two calls with the same "
                    f"parameters at {state(ph.backend.to_numpy(z)[worst], ph.n)}"
                )


def check_closed_loop(factory: type[Controller], ph: PortHamiltonian, label: str) -> None:
    """A finite closed-loop field; dH_d/dt <= 0 for a passive controller, from randomised
    parameters at the sampled states of every task, at every time in TIMES."""
    controller = factory(ControllerSettings())
    backend = ph.backend
    z = states(ph)
    z_np = backend.to_numpy(z)
    with backend.no_graph():
        for task in ordered_tasks(ph.system):
            params = backend.parameters(perturbed(initial_parameters(controller, ph, task), 1))
            for t in TIMES:
                where = Where(task, t, z_np, label)
                u = controller.control(backend.asarray(t), z, params, ph, task)
                field = ph.dynamics(z, u)
                bad = ~np.isfinite(backend.to_numpy(field)).all(axis=1)
                if bad.any():
                    raise ContractError(
                        "the closed-loop field f(z, u(t, z)) is not finite "
                        + where.at(int(np.argmax(bad)), ph.n)
                    )
                if factory.passive:
                    _check_passivity(controller, params, ph, field, where)


@dataclass(frozen=True)
class Where:
    """Where a closed-loop property is evaluated: task, time, states (B, 2n), plant."""

    task: Task
    t: float
    z: np.ndarray
    label: str

    def at(self, row: int, n: int) -> str:
        """``at t = 1.5 s, q = (...), p = (...) (task 'swingup', <plant>)``."""
        return (
            f"at t = {self.t:g} s, {state(self.z[row], n)} (task {self.task.name!r}, {self.label})"
        )


def _check_passivity(
    controller: Controller, params: Any, ph: PortHamiltonian, field: Any, where: Where
) -> None:
    """dH_d/dt = grad H_d . f <= 0 (up to rounding of its terms), and the controller's
    ``desired_energy_rate`` equals it."""
    backend, task = ph.backend, where.task
    z = backend.asarray(where.z)
    grad = backend.grad(lambda x: controller.desired_energy(x, params, ph, task), z)
    terms = backend.to_numpy(grad * field)
    autodiff = terms.sum(axis=1)
    scale = 1.0 + np.abs(terms).sum(axis=1)
    t = backend.asarray(where.t)
    rate = backend.to_numpy(controller.desired_energy_rate(t, z, params, ph, task))
    mismatch = np.abs(rate - autodiff) - RATE_TOLERANCE * scale
    if np.any(mismatch > 0):
        worst = int(np.argmax(mismatch))
        raise ContractError(
            f"desired_energy_rate = {rate[worst]:.9g} W but grad H_d . f = "
            f"{autodiff[worst]:.9g} W " + where.at(worst, ph.n)
        )
    excess = rate - PASSIVITY_TOLERANCE * scale
    if np.any(excess > 0):
        worst = int(np.argmax(excess))
        raise ContractError(
            f"the closed loop is not passive: dH_d/dt = {rate[worst]:.6g} W > 0 "
            + where.at(worst, ph.n)
        )
