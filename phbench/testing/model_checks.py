"""The contract of a model plugin (a ``phbench.LearnedModel`` subclass), all in float64.

A model plugin is a class: ``name``, the ``structure`` trait, a ``Settings`` dataclass and
``init_params``; an instance of it on a true system (n, m, ``periodic``, ``angles``) is
bound to a backend by ``phbench.bind`` according to its structure. The checks:

- ``check_declaration``: a ``LearnedModel`` subclass with a string ``name``, a ``structure``
  of ``phbench.STRUCTURES`` and the methods that structure needs; ``Settings`` a frozen,
  hashable dataclass with a default for every field; ``make_settings()`` and
  ``make_settings(hidden=(8,))`` give one, ``make_settings(no_such_option=1)`` raises
  ``PhbenchError`` naming the key;
- ``check_parameters``: ``init_params(system, settings, seed)`` a tree of finite float numpy
  arrays, equal for equal seeds and different for another seed; ``with_params`` and
  ``with_values`` keep the class and the settings; ``program_key()`` hashable and equal for
  two models that differ only in their parameters;
- ``check_dynamics`` (every structure): f(z, u) (B, 2n) finite at states of the system's
  task ``swingup`` (else its first) with u ~ U(-2, 2);
- ``check_structure``: ``port_hamiltonian``: M^-1 (B, n, n), V (B,), g (B, n, m) and D
  (B, n, n) of the right shapes and finite, M^-1 symmetric positive definite and D
  symmetric positive semidefinite (the system checks of ``phbench.testing.system_checks``:
  such a model has the interface of a ``phbench.System``), H, grad H and f(z, 0) finite;
  ``hamiltonian``: H(z) (B,), g (B, n, m), D (B, n, n) symmetric positive semidefinite,
  H, grad H and f(z, 0) finite; ``vector_field``: not applicable (nothing but f);
- ``check_power_balance``: dH/dt = grad H . f = u^T y - d (``hamiltonian_rate``,
  ``passive_output``, ``natural_dissipation``) to ``IDENTITY_TOLERANCE`` and d >= 0
  (``port_hamiltonian`` and ``hamiltonian``);
- ``check_parity``: f (and H where the model has one) equal on every backend;
- ``check_mass_conditioning`` (``port_hamiltonian``): the freshly initialised model's
  M^-1 over the configurations of every task spans less than ``CONDITION_LIMIT``: the
  largest eigenvalue over them over the smallest, for each seed of ``CONDITION_SEEDS``.

Each physics check but the conditioning runs on two instances (``instances``): the initial
parameters of seed 0 and those plus N(0, 0.3^2) noise (so a last layer that starts at zero
acts); the conditioning is a property of the initialisation only. A check
raises ``ContractError`` naming the property, the instance and the state;
``NotApplicableError`` when the structure has no such property or ``init_params`` refuses
the system with a ``PhbenchError``.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from phbench.backend import Backend
from phbench.core import STRUCTURES, bind
from phbench.errors import PhbenchError
from phbench.learned_model import LearnedModel
from phbench.nn import tree_map
from phbench.simulate import sample_initial_states
from phbench.system import System, Task
from phbench.testing.failures import ContractError, NotApplicableError, state, vector
from phbench.testing.sampling import STATES, configurations, inputs, perturbed
from phbench.testing.system_checks import (
    DEFINITE_TOLERANCE,
    IDENTITY_TOLERANCE,
    PARITY_TOLERANCE,
    check_damping,
    check_finite,
    check_mass_inverse,
    evaluate,
    shapes_of,
)

Array = Any

#: the task whose initial-state distribution the states come from, else the system's first
TASK = "swingup"
#: the methods a model of each structure provides (``phbench.core.bind`` calls them)
METHODS: dict[str, tuple[str, ...]] = {
    "port_hamiltonian": ("mass_inv", "potential", "input_matrix", "damping"),
    "hamiltonian": ("hamiltonian", "input_matrix", "damping"),
    "vector_field": ("vector_field",),
}
PERTURBATION = 0.3  # standard deviation of the noise on the perturbed instance's parameters
UNKNOWN_OPTION = "no_such_option"
#: largest over smallest eigenvalue of an initial M^-1(q) over the configurations, at most
#: (the true two-link plant's is 44, the one-joint plants' 1)
CONDITION_LIMIT = 1e3
#: the seeds whose initial parameters ``check_mass_conditioning`` takes
CONDITION_SEEDS = (0, 1, 2)


@dataclass(frozen=True)
class Instance:
    """A model with parameters and how to name it in a message."""

    label: str
    model: LearnedModel


# -- declarations (no backend) -----------------------------------------------------------
def check_declaration(factory: type) -> None:
    """Subclass, ``name``, ``structure`` and its methods, ``Settings``, ``make_settings``."""
    if not (isinstance(factory, type) and issubclass(factory, LearnedModel)):
        raise ContractError(f"{factory!r} is not a subclass of phbench.LearnedModel")
    name = getattr(factory, "name", None)
    if not isinstance(name, str) or not name:
        raise ContractError(f"name must be a non-empty string, got {name!r}")
    structure = getattr(factory, "structure", None)
    if structure not in STRUCTURES:
        raise ContractError(f"structure must be one of {', '.join(STRUCTURES)}, got {structure!r}")
    missing = [
        method for method in METHODS[structure] if not callable(getattr(factory, method, None))
    ]
    if missing:
        raise ContractError(
            f"structure {structure!r} needs the methods {', '.join(METHODS[structure])}; "
            f"{missing[0]} is missing"
        )
    if inspect.isabstract(factory):
        raise ContractError(
            f"abstract methods not implemented: {', '.join(sorted(factory.__abstractmethods__))}"
        )
    settings = getattr(factory, "Settings", None)
    if not (isinstance(settings, type) and dataclasses.is_dataclass(settings)):
        raise ContractError(f"Settings must be a dataclass, got {settings!r}")
    if not settings.__dataclass_params__.frozen:  # type: ignore[attr-defined]
        raise ContractError(
            f"Settings {settings.__name__} must be a frozen dataclass (@dataclass(frozen=True))"
        )
    no_default = [
        field.name
        for field in dataclasses.fields(settings)
        if field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
    ]
    if no_default:
        raise ContractError(
            f"Settings field {no_default[0]!r} has no default (a config may leave any out)"
        )
    for call, options in (
        ("make_settings()", {}),
        ("make_settings(hidden=(8,))", {"hidden": (8,)}),
    ):
        try:
            value = factory.make_settings(**options)
        except PhbenchError as error:
            raise ContractError(f"{call} raised PhbenchError: {error}") from None
        if not isinstance(value, settings):
            raise ContractError(f"{call} returned {value!r}, not a {settings.__name__}")
        try:
            hash(value)
        except TypeError as error:
            raise ContractError(
                f"{call} is not hashable ({error}): program keys hold the settings"
            ) from None
    _check_unknown_option(factory)


def _check_unknown_option(factory: type[LearnedModel]) -> None:
    """``make_settings(no_such_option=1)`` raises ``PhbenchError`` naming the key."""
    call = f"make_settings({UNKNOWN_OPTION}=1)"
    try:
        factory.make_settings(**{UNKNOWN_OPTION: 1})
    except PhbenchError as error:
        if UNKNOWN_OPTION not in str(error):
            raise ContractError(
                f"{call} raised {str(error)!r}, which does not name the key"
            ) from None
        return
    except Exception as error:
        raise ContractError(
            f"{call} raised {type(error).__name__} ({error}), not a PhbenchError naming the key"
        ) from None
    raise ContractError(f"{call} accepted an unknown option (raise PhbenchError naming it)")


# -- parameters (no backend) -------------------------------------------------------------
def initial_parameters(factory: type[LearnedModel], system: System, seed: int) -> Any:
    """``init_params`` with the default settings; a PhbenchError means not applicable."""
    try:
        return factory.init_params(system, factory.make_settings(), seed)
    except PhbenchError as error:
        raise NotApplicableError(str(error)) from None


def numpy_leaves(tree: Any, prefix: str = "") -> dict[str, Any]:
    """The leaves of a nested dict/list/tuple, as they are (not converted), by path."""
    if isinstance(tree, dict):
        items: Any = tree.items()
    elif isinstance(tree, list | tuple):
        items = enumerate(tree)
    else:
        return {prefix: tree}
    leaves: dict[str, Any] = {}
    for key, value in items:
        leaves |= numpy_leaves(value, f"{prefix}/{key}" if prefix else str(key))
    return leaves


def check_parameters(factory: type[LearnedModel], system: System) -> None:
    """``init_params`` a reproducible tree of finite float numpy arrays that depends on the
    seed; ``with_params``, ``with_values`` and ``program_key`` as the module says."""
    first, again, other = (initial_parameters(factory, system, seed) for seed in (0, 0, 1))
    leaves = numpy_leaves(first)
    for path, leaf in leaves.items():
        if not isinstance(leaf, np.ndarray):
            raise ContractError(
                f"init_params: parameter {path!r} is a {type(leaf).__name__}, not a numpy array "
                "(the same numbers on every backend)"
            )
        if leaf.dtype.kind != "f" or not np.all(np.isfinite(leaf)):
            raise ContractError(
                f"init_params: parameter {path!r} is not a finite float array (dtype {leaf.dtype})"
            )
    repeated, moved = numpy_leaves(again), numpy_leaves(other)
    if repeated.keys() != leaves.keys() or moved.keys() != leaves.keys():
        raise ContractError("init_params gives another tree on another call or seed")
    for path, leaf in leaves.items():
        if not np.array_equal(leaf, repeated[path]):
            raise ContractError(
                f"init_params with seed 0 gives different values of {path!r} on two calls"
            )
    if all(np.array_equal(leaf, moved[path]) for path, leaf in leaves.items()):
        raise ContractError("init_params gives the same parameters for seeds 0 and 1")
    settings = factory.make_settings()
    model = factory(system, settings, first)
    for call, changed in (
        ("with_params", model.with_params(other)),
        ("with_values", model.with_values(model.values)),
    ):
        if type(changed) is not factory:
            raise ContractError(
                f"{call} gives a {type(changed).__name__}, not a {factory.__name__}"
            )
        if changed.settings != settings:
            raise ContractError(f"{call} changes the settings to {changed.settings!r}")
    key = model.program_key()
    try:
        hash(key)
    except TypeError as error:
        raise ContractError(f"program_key() is not hashable: {error}") from None
    if model.with_params(other).program_key() != key:
        raise ContractError(
            "program_key() differs between two models that differ only in their parameters "
            "(it must name what a compiled program closes over, not the weights)"
        )


# -- instances and states ----------------------------------------------------------------
def instances(factory: type[LearnedModel], system: System) -> list[Instance]:
    """The model with the default settings at the initial parameters of seed 0, and at
    those plus N(0, PERTURBATION^2) noise on every entry."""
    settings = factory.make_settings()
    params = initial_parameters(factory, system, 0)
    return [
        Instance("initial parameters, seed 0", factory(system, settings, params)),
        Instance(
            f"perturbed parameters, seed 0 + N(0, {PERTURBATION:g}^2)",
            factory(system, settings, perturbed(params, 0, PERTURBATION)),
        ),
    ]


def bound(model: LearnedModel, backend: Backend) -> Any:
    """The model with its parameters as backend arrays, bound by its structure."""
    return bind(model.with_params(tree_map(backend.asarray, model.params)), backend)


def model_task(system: System) -> Task:
    """The system's task ``TASK``, else its first."""
    return system.tasks.get(TASK) or next(iter(system.tasks.values()))


def model_states(ph: Any, system: System, count: int = STATES) -> tuple[Array, np.ndarray]:
    """``count`` initial states of ``model_task`` in the model's coordinates (backend array
    (B, 2n), ``sample_initial_states``) and inputs u ~ U(-2, 2) (numpy (B, m))."""
    return sample_initial_states(ph, model_task(system), count, 0), inputs(count, ph.m)


def _first_bad(array: np.ndarray) -> int | None:
    """The first row of ``array`` (B, ...) with a non-finite entry, else None."""
    bad = ~np.isfinite(array.reshape(len(array), -1)).all(axis=1)
    return int(np.argmax(bad)) if bad.any() else None


# -- every structure ---------------------------------------------------------------------
def check_dynamics(ph: Any, system: System, label: str) -> None:
    """f(z, u) (B, 2n), finite, at the states of ``model_states``."""
    backend = ph.backend
    z, u = model_states(ph, system)
    z_np = backend.to_numpy(z)
    with backend.no_graph():
        field = backend.to_numpy(ph.dynamics(z, backend.asarray(u)))
    expected = (len(z_np), 2 * ph.n)
    if field.shape != expected:
        raise ContractError(
            f"f(z, u) has shape {field.shape} for z of shape {z_np.shape} and u of shape "
            f"{u.shape}, expected {expected} ({label})"
        )
    worst = _first_bad(field)
    if worst is not None:
        raise ContractError(
            f"f(z, u) is not finite at {state(z_np[worst], ph.n)}, u = {vector(u[worst])} "
            f"({label}): f = {vector(field[worst])}"
        )


# -- structure ---------------------------------------------------------------------------
def _energy_structure(ph: Any, what: str) -> None:
    """Not applicable to a model without energy (``vector_field``)."""
    if ph.structure == "vector_field":
        raise NotApplicableError(f"a vector_field model has no {what}: only f(z, u) is checked")


def check_structure(ph: Any, system: System, label: str) -> None:
    """The functions of the model's structure: shapes, finiteness, M^-1 > 0, D >= 0."""
    _energy_structure(ph, "H, g or D")
    q = configurations(system)
    if ph.structure == "port_hamiltonian":
        for function, shape in shapes_of(ph, len(q)).items():
            evaluate(ph, function, q, shape)
        check_mass_inverse(ph, q, label)
    else:
        evaluate(ph, "input_matrix", q, (len(q), ph.n, ph.m))
    check_damping(ph, q, label)
    z, _ = model_states(ph, system)
    if ph.structure == "hamiltonian":
        value = ph.backend.to_numpy(ph.system.hamiltonian(ph.xp, z))
        if value.shape != (z.shape[0],):
            raise ContractError(
                f"hamiltonian returned shape {value.shape} for z of shape {tuple(z.shape)}, "
                f"expected {(z.shape[0],)}"
            )
    check_finite(ph, z, label)


def check_power_balance(ph: Any, system: System, label: str) -> None:
    """dH/dt = grad H . f(z, u) (``hamiltonian_rate``) equals u^T y - d (``passive_output``,
    ``natural_dissipation``) to IDENTITY_TOLERANCE (1 + |u^T y| + |d| + |dH/dt|), and
    d >= -DEFINITE_TOLERANCE (the same scale), at the states of ``model_states``."""
    _energy_structure(ph, "energy")
    backend = ph.backend
    z, u = model_states(ph, system)
    z_np, u_array = backend.to_numpy(z), backend.asarray(u)
    supplied = np.sum(u * backend.to_numpy(ph.passive_output(z)), axis=-1)
    dissipated = backend.to_numpy(ph.natural_dissipation(z))
    rate = backend.to_numpy(ph.hamiltonian_rate(z, u_array))
    for name, value in (("u^T y", supplied), ("d", dissipated), ("dH/dt", rate)):
        if value.shape != (len(z_np),):
            raise ContractError(
                f"{name} has shape {value.shape}, expected {(len(z_np),)} ({label})"
            )
    expected = supplied - dissipated
    scale = 1.0 + np.abs(supplied) + np.abs(dissipated) + np.abs(rate)
    error = np.abs(rate - expected) - IDENTITY_TOLERANCE * scale
    if not np.all(error <= 0):
        worst = int(np.argmax(np.nan_to_num(error, nan=np.inf)))
        raise ContractError(
            f"power balance fails at {state(z_np[worst], ph.n)}, u = {vector(u[worst])} "
            f"({label}): dH/dt = grad H . f = {rate[worst]:.9g} but u^T y - d = "
            f"{expected[worst]:.9g}"
        )
    if np.any(dissipated < -DEFINITE_TOLERANCE * scale):
        worst = int(np.argmin(dissipated))
        raise ContractError(
            f"natural dissipation d = {dissipated[worst]:.6g} < 0 at "
            f"{state(z_np[worst], ph.n)} ({label})"
        )


# -- backends ----------------------------------------------------------------------------
def _outputs(ph: Any, z: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
    """f(z, u), and H(z) for a model with energy, as numpy."""
    backend = ph.backend
    z_array = backend.asarray(z)
    values = {"f(z, u)": backend.to_numpy(ph.dynamics(z_array, backend.asarray(u)))}
    if ph.structure != "vector_field":
        values["H(z)"] = backend.to_numpy(ph.hamiltonian(z_array))
    return values


def check_parity(instance: Instance, system: System, backends: Sequence[Backend]) -> None:
    """f (and H) of one instance on every backend equal the first backend's at the states of
    ``model_states`` (drawn on the first): max |a - b| / max |a| <= PARITY_TOLERANCE."""
    reference = bound(instance.model, backends[0])
    z, u = model_states(reference, system)
    z_np = backends[0].to_numpy(z)
    expected = _outputs(reference, z_np, u)
    for backend in backends[1:]:
        found = _outputs(bound(instance.model, backend), z_np, u)
        for name, value in expected.items():
            gap = np.abs(value - found[name]).reshape(len(z_np), -1).max(axis=1)
            difference = float(gap.max() / max(float(np.abs(value).max()), 1e-300))
            if not difference <= PARITY_TOLERANCE:
                worst = int(np.argmax(np.nan_to_num(gap, nan=np.inf)))
                raise ContractError(
                    f"{backends[0].name} and {backend.name} give {name} differing by "
                    f"{difference:.3g} (relative) > {PARITY_TOLERANCE:g}; largest at "
                    f"{state(z_np[worst], system.n)} ({instance.label})"
                )


# -- initial conditioning ----------------------------------------------------------------
def check_mass_conditioning(factory: type[LearnedModel], system: System, backend: Backend) -> None:
    """``port_hamiltonian``: at the initial parameters (default settings) of each seed of
    ``CONDITION_SEEDS``, M^-1(q) (n, n) at ``configurations`` (every task's q* and q ~
    U(q box)) has max_q lambda_max(q) / min_q lambda_min(q) < ``CONDITION_LIMIT``.

    One ratio over all the configurations, not one per q: a one-joint M^-1 (1, 1) that
    starts near 0 at some q is as collapsed as a singular direction of an (n, n) one. A
    direction of M^-1 that starts at a thousandth of the largest learns slowly: for a
    factor M^-1 = L L^T (or L^T L) the gradient of a singular value sigma of L is
    proportional to sigma, i.e. to sqrt(lambda). The check is scale-free, so it sees a
    collapse only relative to the largest eigenvalue: a random square factor L^T L + eps I
    with eps = 1e-6 fails it (ratios ~2e4), the same with eps = 1e-3 passes (ratios 9 to
    133 on the built-in plants: the floor stops the collapse), as does an M^-1 that starts
    uniformly small.
    """
    if factory.structure != "port_hamiltonian":
        raise NotApplicableError(f"a {factory.structure} model has no M^-1(q)")
    q = configurations(system)
    settings = factory.make_settings()
    for seed in CONDITION_SEEDS:
        model = factory(system, settings, initial_parameters(factory, system, seed))
        ph = bound(model, backend)
        value = evaluate(ph, "mass_inv", q, (len(q), ph.n, ph.n))
        eigenvalues = np.linalg.eigvalsh(0.5 * (value + np.swapaxes(value, -1, -2)))
        low, high = int(np.argmin(eigenvalues[:, 0])), int(np.argmax(eigenvalues[:, -1]))
        smallest, largest = eigenvalues[low, 0], eigenvalues[high, -1]
        ratio = largest / smallest if smallest > 0 else np.inf
        if not ratio < CONDITION_LIMIT:
            raise ContractError(
                f"M^-1(q) at the initial parameters of seed {seed} is ill-conditioned over "
                f"the tasks' configurations: eigenvalues from {smallest:.3g} at q = "
                f"{vector(q[low])} to {largest:.3g} at q = {vector(q[high])}, a ratio of "
                f"{ratio:.3g} >= {CONDITION_LIMIT:g}; a direction this small hardly learns "
                "(its gradient is proportional to its factor's size): start M^-1 at a set "
                "scale, e.g. a Cholesky factor with a softplus diagonal"
            )
