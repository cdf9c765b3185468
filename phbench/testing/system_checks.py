"""The contract of a system plugin: one function per property, all in float64.

For a plant with M^-1(q) (B, n, n), V(q) (B,), g(q) (B, n, m) and D(q) (B, n, n), the core
derives H = 1/2 p^T M^-1 p + V, grad H by autodiff and f = F grad H + G u. The plugin must
give:

- a declaration that phbench can use (``check_declaration``), four functions that return
  the shapes n and m declare on a probe batch of configurations (``check_function_shapes``;
  a system that fails it is not checked further), well-formed tasks (``check_tasks``) and
  parameter distributions that draw valid plants (``check_parameters``);
- M^-1 symmetric positive definite, D symmetric positive semidefinite, g of full column
  rank, at sampled configurations (``check_mass_inverse``, ``check_damping``,
  ``check_input_matrix``);
- finite H, grad H and f at sampled states (``check_finite``);
- the power balance dH/dt = u^T y - dH/dp^T D dH/dp, where dH/dt is measured by finite
  differences of H along f, independent of autodiff (``check_power_balance``);
- H conserved along rk4 rollouts with D = 0 and u = 0 (``check_energy_conservation``);
- ``periodic`` flags that match the functions' 2 pi-periodicity (``check_periodicity``);
- a batch of plants evaluated in one call, state k on plant k, equal to each plant alone
  (``check_plant_batch``);
- the same rollout on every backend (``parity_rollouts``, ``check_backend_parity``).

Each check raises ``ContractError`` naming the property, the plant and the state.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from phbench.backend import Backend, time_grid
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.programs import plant_batch
from phbench.shapes import expected_shapes, system_shape_error
from phbench.simulate import constant_input_rollout, sample_initial_states
from phbench.system import ADMISSIBLE, PERTURBATION_ROLES, Parameter, System, Task
from phbench.testing.failures import ContractError, location, state, vector
from phbench.testing.sampling import Plant, Undamped, configurations, ordered_tasks

Array = Any

SYMMETRY_TOLERANCE = 1e-10  # |A - A^T| <= tol (1 + max |A|)
DEFINITE_TOLERANCE = 1e-12  # eigenvalues of D >= -tol (1 + max |eig|); of M^-1 > 0
RANK_TOLERANCE = 1e-10  # smallest singular value of g > tol max(1, largest)
IDENTITY_TOLERANCE = 1e-9  # |grad H . f - (u^T y - d)| <= tol (1 + sum of magnitudes)
POWER_TOLERANCE = 1e-6  # the same for dH/dt by finite differences of H along f
PERIOD_TOLERANCE = 1e-9  # |F(q + 2 pi e_i) - F(q)| <= tol (1 + |F(q)|)
BATCH_TOLERANCE = 1e-12  # |F_batch - F_alone| <= tol (1 + |F_alone|)
#: rk4 with D = 0 and u = 0 over ENERGY_HORIZON s at ENERGY_DT s: max |H(t) - H(0)| / |H|.
ENERGY_HORIZON, ENERGY_DT, ENERGY_TOLERANCE, ENERGY_STATES = 1.0, 1e-3, 1e-6, 4
#: rk4 rollouts on every backend over PARITY_HORIZON s at PARITY_DT s: max|a - b| / max|a|.
PARITY_HORIZON, PARITY_DT, PARITY_TOLERANCE, PARITY_STATES = 1.0, 1e-2, 1e-10, 4


# -- declarations (no backend) -----------------------------------------------------------
def check_declaration(factory: type) -> None:
    """A ``phbench.System`` subclass with name, n, m, angles, periodic, parameters, tasks."""
    if not (isinstance(factory, type) and issubclass(factory, System)):
        raise ContractError(f"{factory!r} is not a subclass of phbench.System")
    for key in ("n", "m"):
        value = getattr(factory, key, None)
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ContractError(f"{key} must be a positive int, got {value!r}")
    if factory.m > factory.n:
        raise ContractError(
            f"m = {factory.m} inputs exceed n = {factory.n}: g cannot have full column rank"
        )
    for key in ("angles", "periodic"):
        flags = getattr(factory, key, None)
        if not (isinstance(flags, tuple) and all(isinstance(flag, bool) for flag in flags)):
            raise ContractError(f"{key} must be a tuple of bools, got {flags!r}")
        if len(flags) != factory.n:
            raise ContractError(f"{key} has {len(flags)} entries, expected n = {factory.n}")
    for i, (angle, periodic) in enumerate(zip(factory.angles, factory.periodic, strict=True)):
        if periodic and not angle:
            raise ContractError(f"q{i + 1} is declared periodic but not an angle")
    for key, kind in (("parameters", Parameter), ("tasks", Task)):
        table = getattr(factory, key, None)
        if not isinstance(table, dict) or not all(
            isinstance(name, str) and isinstance(value, kind) for name, value in table.items()
        ):
            raise ContractError(f"{key} must be a dict of str -> {kind.__name__}")
    if not factory.tasks:
        raise ContractError("no task declared (tasks is empty)")
    if factory.task_by_default() not in factory.tasks:
        known = ", ".join(sorted(factory.tasks))
        raise ContractError(f"default_task {factory.default_task!r} is not a task ({known})")
    for role, names in factory.perturbation_roles.items():
        if role not in PERTURBATION_ROLES:
            raise ContractError(
                f"perturbation role {role!r} is not one of {', '.join(PERTURBATION_ROLES)}"
            )
        unknown = [name for name in names if name not in factory.parameters]
        if unknown:
            raise ContractError(f"perturbation role {role!r} names unknown parameters {unknown}")
    factory()


def shape_failure(system: System, backend: Backend) -> str:
    """Why the system's M^-1, V, g and D disagree with its n and m on the probe batch
    (``phbench.shapes.system_shape_error``, with the line a function raised at), or ""."""
    error = system_shape_error(system, backend)
    if error is None:
        return ""
    cause = error.__cause__
    return f"{error}{location(cause) if cause is not None else ''}"


def check_function_shapes(system: System, backend: Backend) -> None:
    """M^-1 (B, n, n), V (B,), g (B, n, m) and D (B, n, n) for q (B, n), the probe batch."""
    failure = shape_failure(system, backend)
    if failure:
        raise ContractError(failure)


def check_tasks(factory: type[System]) -> None:
    """Every task: its key is its name, q* has n finite entries, both boxes low < high."""
    for key, task in factory.tasks.items():
        if task.name != key:
            raise ContractError(f"task {key!r} is named {task.name!r}")
        target = np.asarray(task.target_q, dtype=float)
        if target.shape != (factory.n,):
            raise ContractError(
                f"task {key!r}: target q* = {task.target_q!r} has {target.size} entries, "
                f"expected n = {factory.n}"
            )
        if not np.all(np.isfinite(target)):
            raise ContractError(f"task {key!r}: target q* = {vector(target)} is not finite")
        if task.n != factory.n:
            raise ContractError(f"task {key!r} has {task.n} coordinates, expected n = {factory.n}")
        try:
            task.q_limits(), task.qdot_limits()
        except PhbenchError as error:
            raise ContractError(str(error)) from None


def check_parameters(factory: type[System], plants: Sequence[Plant]) -> None:
    """Parameter names usable in configs, finite defaults inside their U(low, high), draws
    reproducible and inside the bounds, and every drawn plant constructible (``plants``)."""
    for key, spec in factory.parameters.items():
        where = f"parameter {key!r}"
        if not key.isidentifier() or hasattr(System, key):
            raise ContractError(
                f"{where}: not an identifier, or it shadows System.{key} (the value becomes "
                "an attribute of the instance)"
            )
        if spec.admissible not in ADMISSIBLE:
            raise ContractError(
                f"{where}: admissible must be one of {', '.join(ADMISSIBLE)}, "
                f"got {spec.admissible!r}"
            )
        if not spec.admits(spec.default):
            raise ContractError(
                f"{where}: default {spec.default!r} is not {ADMISSIBLE[spec.admissible]}"
            )
        if (spec.low is None) != (spec.high is None):
            raise ContractError(f"{where}: give both low and high, or neither")
        if spec.has_distribution and not (spec.low < spec.high):  # type: ignore[operator]
            raise ContractError(f"{where}: U({spec.low}, {spec.high}) is not low < high")
        if spec.has_distribution and not spec.low <= spec.default <= spec.high:  # type: ignore[operator]
            raise ContractError(
                f"{where}: default {spec.default} lies outside U({spec.low}, {spec.high})"
            )
        if spec.has_distribution and not _admits_closure(spec):
            raise ContractError(
                f"{where}: U({spec.low}, {spec.high}) reaches values that are not "
                f"{ADMISSIBLE[spec.admissible]}"
            )
    first = factory.sample_parameters(np.random.default_rng(0))
    if first != factory.sample_parameters(np.random.default_rng(0)):
        raise ContractError("sample_parameters gives different values for the same seed")
    if set(first) != set(factory.parameters):
        raise ContractError("sample_parameters does not return every parameter")
    for plant in plants:
        for key, spec in factory.parameters.items():
            value = plant.system.values[key]
            if spec.has_distribution and not spec.low <= value <= spec.high:  # type: ignore[operator]
                raise ContractError(f"{plant.label}: {key} = {value} is outside its bounds")


def _admits_closure(spec: Parameter) -> bool:
    """Whether U(low, high) lies in the closure of the admissible set (U(0, 2) is fine for
    a positive parameter: 0 is drawn with probability 0)."""
    return spec.admissible == "real" or spec.low >= 0  # type: ignore[operator]


# -- structure at sampled configurations -------------------------------------------------
def evaluate(ph: PortHamiltonian, function: str, q: np.ndarray, shape: tuple[int, ...]) -> Any:
    """``system.<function>(xp, q)`` as numpy, checked for its shape and finiteness."""
    value = ph.backend.to_numpy(getattr(ph.system, function)(ph.xp, ph.backend.asarray(q)))
    if value.shape != shape:
        raise ContractError(
            f"{function} returned shape {value.shape} for q of shape {q.shape}, expected {shape}"
        )
    bad = ~np.isfinite(value.reshape(len(q), -1)).all(axis=1)
    if bad.any():
        raise ContractError(f"{function} is not finite at q = {vector(q[np.argmax(bad)])}")
    return value


def _definite(
    ph: PortHamiltonian, function: str, symbol: str, q: np.ndarray, label: str, strict: bool
) -> None:
    """``system.<function>`` (B, n, n) symmetric, with every eigenvalue > 0 (``strict``)
    or >= -DEFINITE_TOLERANCE (1 + max |eigenvalue|), at every row of q (B, n)."""
    value = evaluate(ph, function, q, (len(q), ph.n, ph.n))
    asymmetry = np.abs(value - np.swapaxes(value, -1, -2)).max(axis=(1, 2))
    bound = SYMMETRY_TOLERANCE * (1.0 + np.abs(value).max(axis=(1, 2)))
    if np.any(asymmetry > bound):
        worst = int(np.argmax(asymmetry - bound))
        raise ContractError(
            f"{symbol} is not symmetric at q = {vector(q[worst])} ({label}): "
            f"max |A - A^T| = {asymmetry[worst]:.3g}"
        )
    eigenvalues = np.linalg.eigvalsh(value)
    floor = 0.0 if strict else -DEFINITE_TOLERANCE * (1.0 + np.abs(eigenvalues).max(axis=1))
    margin = eigenvalues[:, 0] - floor
    if np.any(margin <= 0.0 if strict else margin < 0.0):
        worst = int(np.argmin(margin))
        kind = "positive definite" if strict else "positive semidefinite"
        raise ContractError(
            f"{symbol} is not {kind} at q = {vector(q[worst])} ({label}): "
            f"smallest eigenvalue {eigenvalues[worst, 0]:.6g}"
        )


def check_mass_inverse(ph: PortHamiltonian, q: np.ndarray, label: str) -> None:
    """M^-1(q) = M^-1(q)^T with every eigenvalue > 0, at every row of q (K, n)."""
    _definite(ph, "mass_inv", "M^-1(q)", q, label, strict=True)


def check_damping(ph: PortHamiltonian, q: np.ndarray, label: str) -> None:
    """D(q) = D(q)^T with every eigenvalue >= 0 (up to rounding), at every row of q."""
    _definite(ph, "damping", "D(q)", q, label, strict=False)


def check_input_matrix(ph: PortHamiltonian, q: np.ndarray, label: str) -> None:
    """g(q) (n, m) has full column rank m at every row of q."""
    value = evaluate(ph, "input_matrix", q, (len(q), ph.n, ph.m))
    singular = np.linalg.svd(value, compute_uv=False)
    ratio = singular[:, -1] / np.maximum(1.0, singular[:, 0])
    if np.any(ratio <= RANK_TOLERANCE):
        worst = int(np.argmin(ratio))
        raise ContractError(
            f"g(q) does not have full column rank at q = {vector(q[worst])} ({label}): "
            f"singular values {vector(singular[worst])}"
        )


# -- energy, gradient and power balance at sampled states --------------------------------
def check_finite(ph: PortHamiltonian, z: Array, label: str) -> None:
    """H (B,), grad H (B, 2n) and the unforced field f(z, 0) (B, 2n) are finite."""
    backend, batch = ph.backend, z.shape[0]
    z_np = backend.to_numpy(z)
    u = backend.asarray(np.zeros((batch, ph.m)))
    for name, value, shape in (
        ("H", ph.hamiltonian(z), (batch,)),
        ("grad H", ph.grad_hamiltonian(z), (batch, 2 * ph.n)),
        ("f(z, 0)", ph.dynamics(z, u), (batch, 2 * ph.n)),
    ):
        array = backend.to_numpy(value)
        if array.shape != shape:
            raise ContractError(f"{name} has shape {array.shape}, expected {shape}")
        bad = ~np.isfinite(array.reshape(batch, -1)).all(axis=1)
        if bad.any():
            worst = int(np.argmax(bad))
            raise ContractError(
                f"{name} is not finite at {state(z_np[worst], ph.n)} ({label}): "
                f"{name} = {vector(array[worst])}"
            )


def check_power_balance(ph: PortHamiltonian, z: Array, u: np.ndarray, label: str) -> None:
    """dH/dt = u^T y - d at states z (B, 2n) and inputs u (B, m), with y = g^T dH/dp and
    d = dH/dp^T D dH/dp >= 0, two ways:

    - grad H . f(z, u) with grad H by autodiff (the core's identity);
    - d/ds H(z + s f) at s = 0 by the fourth-order central difference
      [-H(2h) + 8 H(h) - 8 H(-h) + H(-2h)] / (12 h), h = 1e-3 / max(1, |f|): independent of
      autodiff, so a gradient that does not belong to H fails here.
    """
    backend, xp = ph.backend, ph.xp
    z_np = backend.to_numpy(z)
    u_array = backend.asarray(u)
    supplied = np.sum(u * backend.to_numpy(ph.passive_output(z)), axis=-1)
    dissipated = backend.to_numpy(ph.natural_dissipation(z))
    expected = supplied - dissipated
    field = backend.to_numpy(ph.dynamics(z, u_array))
    autodiff = backend.to_numpy(ph.hamiltonian_rate(z, u_array))
    step = 1e-3 / np.maximum(1.0, np.linalg.norm(field, axis=-1))
    shifted = [z_np + k * step[:, None] * field for k in (2, 1, -1, -2)]
    energies = backend.to_numpy(ph.hamiltonian(xp.concat([backend.asarray(s) for s in shifted])))
    h2, h1, m1, m2 = np.split(energies, 4)
    measured = (-h2 + 8.0 * h1 - 8.0 * m1 + m2) / (12.0 * step)
    scale = 1.0 + np.abs(supplied) + np.abs(dissipated) + np.abs(measured)
    for name, value, bound in (
        ("grad H . f (autodiff)", autodiff, IDENTITY_TOLERANCE * scale),
        ("dH/dt along f (finite differences of H)", measured, POWER_TOLERANCE * scale),
    ):
        error = np.abs(value - expected) - bound
        if np.any(error > 0):
            worst = int(np.argmax(error))
            raise ContractError(
                f"power balance fails at {state(z_np[worst], ph.n)}, u = {vector(u[worst])} "
                f"({label}): {name} = {value[worst]:.9g} but u^T y - d = {expected[worst]:.9g}"
            )
    if np.any(dissipated < -DEFINITE_TOLERANCE * scale):
        worst = int(np.argmin(dissipated))
        raise ContractError(
            f"natural dissipation d = {dissipated[worst]:.6g} < 0 at "
            f"{state(z_np[worst], ph.n)} ({label})"
        )


# -- rollouts ----------------------------------------------------------------------------
def rollout(ph: PortHamiltonian, ts: np.ndarray, z0: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The rk4 rollout from z0 (B, 2n) under constant u (B, m), forward only: (T, B, 2n)."""
    backend = ph.backend
    with backend.no_graph():
        traj = constant_input_rollout(ph, ts)(backend.asarray(z0), backend.asarray(u))
    return backend.to_numpy(traj)


def energies(ph: PortHamiltonian, traj: np.ndarray) -> np.ndarray:
    """H along a trajectory (T, B, 2n): (T, B)."""
    steps, batch, width = traj.shape
    flat = ph.backend.asarray(traj.reshape(steps * batch, width))
    with ph.backend.no_graph():
        return ph.backend.to_numpy(ph.hamiltonian(flat)).reshape(steps, batch)


def task_states(ph: PortHamiltonian, per_task: int, seed: int = 0) -> np.ndarray:
    """``per_task`` initial states from every task's distribution, as numpy (B, 2n)."""
    rows = [
        ph.backend.to_numpy(sample_initial_states(ph, task, per_task, seed))
        for task in ordered_tasks(ph.system)
    ]
    return np.concatenate(rows)


def check_energy_conservation(system: System, backend: Backend) -> None:
    """With D = 0 and u = 0 the flow conserves H: rk4 at dt = ENERGY_DT (float64) keeps
    max_t |H(t) - H(0)| / max_t |H(t)| below ENERGY_TOLERANCE over ENERGY_HORIZON s, from
    ENERGY_STATES initial states of every task (default parameters)."""
    ph = PortHamiltonian(Undamped(system), backend)  # type: ignore[arg-type]
    z0 = task_states(ph, ENERGY_STATES)
    ts = time_grid(ENERGY_HORIZON, ENERGY_DT)
    energy = energies(ph, rollout(ph, ts, z0, np.zeros((len(z0), ph.m))))
    change = np.abs(energy - energy[0])
    drift = change.max(axis=0) / np.maximum(np.abs(energy).max(axis=0), 1e-300)
    if not np.all(np.isfinite(drift)) or np.any(drift > ENERGY_TOLERANCE):
        worst = int(np.argmax(np.where(np.isfinite(drift), drift, np.inf)))
        at = int(np.argmax(np.where(np.isfinite(change[:, worst]), change[:, worst], np.inf)))
        raise ContractError(
            f"energy is not conserved with D = 0, u = 0 from {state(z0[worst], ph.n)} "
            f"(default parameters): relative drift {drift[worst]:.3g} > {ENERGY_TOLERANCE:g} "
            f"over {ENERGY_HORIZON:g} s (rk4, dt = {ENERGY_DT:g} s); H(0) = "
            f"{energy[0, worst]:.9g} J, H({ts[at]:g} s) = {energy[at, worst]:.9g} J"
        )


def parity_rollouts(phs: Sequence[PortHamiltonian], ts: np.ndarray) -> list[np.ndarray]:
    """rk4 rollouts of the same plant on several backends from the same PARITY_STATES
    initial states per task (drawn on the first) and inputs u ~ U(-2, 2): [(T, B, 2n)]."""
    z0 = task_states(phs[0], PARITY_STATES)
    u = np.random.default_rng(5).uniform(-2.0, 2.0, size=(len(z0), phs[0].m))
    return [rollout(ph, ts, z0, u) for ph in phs]


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |a|."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(a)))


def check_backend_parity(system: System, backends: Sequence[Backend]) -> None:
    """Every backend's rk4 rollout equals the first's to PARITY_TOLERANCE (float64)."""
    phs = [PortHamiltonian(system, backend) for backend in backends]
    ts = time_grid(PARITY_HORIZON, PARITY_DT)
    reference, *others = parity_rollouts(phs, ts)
    for backend, traj in zip(backends[1:], others, strict=True):
        difference = relative_difference(reference, traj)
        if not difference <= PARITY_TOLERANCE:
            gap = np.abs(reference - traj).max(axis=2)
            at, worst = np.unravel_index(np.argmax(np.nan_to_num(gap, nan=np.inf)), gap.shape)
            raise ContractError(
                f"{backends[0].name} and {backend.name} rollouts differ by {difference:.3g} "
                f"(relative) > {PARITY_TOLERANCE:g}; largest at t = {ts[at]:g} s from "
                f"{state(reference[0, worst], system.n)} (default parameters)"
            )


def shapes_of(ph: PortHamiltonian, batch: int) -> dict[str, tuple[int, ...]]:
    """The four pH functions and the shapes they return for ``batch`` configurations."""
    return expected_shapes(ph.n, ph.m, batch)


# -- batches of plants -------------------------------------------------------------------
ELEMENTWISE = (
    "parameters must combine with per-configuration values elementwise (a parameter may be "
    "an array with one entry per configuration)"
)


def check_plant_batch(plants: Sequence[Plant], backend: Backend) -> None:
    """M^-1, V, g and D of a batch of plants (every parameter an array (K,),
    ``phbench.programs.plant_batch``) at K configurations, configuration k on plant
    k mod P, equal each plant alone at its configurations to BATCH_TOLERANCE. This is what
    lets sweeps, simulations and evaluations run many plants in one call: the functions
    must combine parameters with per-configuration quantities elementwise."""
    template = plants[0].system
    q = configurations(template)
    owner = np.arange(len(q)) % len(plants)
    draws = [plants[k].system.values for k in owner]
    batch = PortHamiltonian(plant_batch(template, draws, backend), backend)
    for name, shape in shapes_of(batch, len(q)).items():
        try:
            together = evaluate(batch, name, q, shape)
        except (ContractError, TypeError, ValueError, RuntimeError) as error:
            raise ContractError(f"a batch of plants: {error}; {ELEMENTWISE}") from None
        for index, plant in enumerate(plants):
            rows = owner == index
            alone = PortHamiltonian(plant.system, backend)
            value = evaluate(alone, name, q[rows], (int(rows.sum()), *shape[1:]))
            gap = np.abs(together[rows] - value).reshape(len(value), -1).max(axis=1)
            limit = BATCH_TOLERANCE * (1 + np.abs(value).reshape(len(value), -1).max(axis=1))
            if np.any(gap > limit):
                worst = int(np.argmax(gap - limit))
                raise ContractError(
                    f"{name} of a batch of plants differs from {plant.label} alone by "
                    f"{gap[worst]:.3g} at q = {vector(q[rows][worst])}; {ELEMENTWISE}"
                )


# -- periodicity -------------------------------------------------------------------------
def check_periodicity(ph: PortHamiltonian, q: np.ndarray, label: str) -> None:
    """A coordinate declared periodic: M^-1, V, g and D are unchanged by q_i -> q_i + 2 pi.
    An angle declared non-periodic: at least one of them changes somewhere (else the
    declaration is wrong, and errors in q_i would not be wrapped)."""
    n, batch = ph.n, len(q)
    shapes = shapes_of(ph, batch)
    values = {name: evaluate(ph, name, q, shape) for name, shape in shapes.items()}
    for i in range(n):
        if not ph.system.angles[i]:
            continue
        shifted = q.copy()
        shifted[:, i] += 2.0 * np.pi
        differs = {}
        for name, shape in shapes.items():
            moved = evaluate(ph, name, shifted, shape).reshape(batch, -1)
            base = values[name].reshape(batch, -1)
            gap = np.abs(moved - base).max(axis=1) - PERIOD_TOLERANCE * (1 + np.abs(base).max(1))
            if np.any(gap > 0):
                differs[name] = (int(np.argmax(gap)), base, moved)
        if ph.system.periodic[i] and differs:
            name, (worst, base, moved) = next(iter(differs.items()))
            raise ContractError(
                f"q{i + 1} is declared periodic, but {name} changes under q{i + 1} -> "
                f"q{i + 1} + 2 pi at q = {vector(q[worst])} ({label}): {vector(base[worst])} "
                f"-> {vector(moved[worst])}"
            )
        if not ph.system.periodic[i] and not differs:
            raise ContractError(
                f"q{i + 1} is an angle declared non-periodic, but M^-1, V, g and D are "
                f"2 pi-periodic in it at all {batch} sampled configurations ({label}): "
                "declare it periodic"
            )
