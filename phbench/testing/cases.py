"""The contract matrix: which check runs on which plugins, and how one case runs.

A case is one check on one system (``torsional``), a system on a backend
(``torsional-jax``), a system, a controller and a backend (``torsional-oes-jax``), a model
plugin (``neural_ph``), a model on a system (``torsional-neural_ph``) or a model on a
system and a backend (``torsional-neural_ph-torch``). ``contract_cases`` lists every case
of the registry that involves a plugin under test, so a new system is checked on every
backend and with every controller, a new controller on every system and a new backend with
everything, "every" meaning the plugins of the registry given: ``matrix_registry`` narrows
the installed ones to the built-ins and the packages of the plugins under test, so unrelated
installed plugins neither add cases nor change a verdict; the one-run sweep of
``sweep_run`` (``phbench.testing.sweep_run``) pairs each system and controller on one
backend, the reference one, unless backends are named. A
model's cases are those of the model named (``phbench.testing.model_checks``): on every
system, on the reference backend unless backends are named too, and its parity on every
backend. ``execute`` runs one case (raising ``ContractError``, ``NotApplicableError`` or
``NotRunError``); ``run_case`` turns that into a ``CheckResult``.

The ``declaration`` case of a system also evaluates its four functions on a probe batch
(``phbench.shapes``): when one returns a shape that n and m do not declare (or raises on a q
of the declared shape), that case fails with the one line that says so, and every case
that evaluates the system's functions (all but ``DECLARATION_CHECKS``) is not run
(``NOT_RUN``), instead of failing with whatever the wrong shape breaks downstream.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Collection
from dataclasses import dataclass
from functools import cache
from typing import Any, Literal

from phbench.backend import Backend
from phbench.core import PortHamiltonian
from phbench.registry import BUILTIN_DISTRIBUTION, REFERENCE_BACKEND, Registry, default_registry
from phbench.shapes import ShapeError
from phbench.testing import controller_checks, model_checks, system_checks
from phbench.testing.experiment_checks import check_experiment_kind
from phbench.testing.failures import ContractError, NotApplicableError, NotRunError, raised
from phbench.testing.sampling import Plant, configurations, inputs, plants, states

Scope = Literal[
    "system",
    "backend",
    "parity",
    "controller",
    "sweep",
    "experiment",
    "model",
    "model_system",
    "model_backend",
]
#: the scopes of a model plugin's cases: the class alone, on a system, on a system and backend
MODEL_SCOPES: tuple[Scope, ...] = ("model", "model_system", "model_backend")
#: the model checks of an energy: not listed for a model without one (``vector_field``)
ENERGY_CHECKS: frozenset[str] = frozenset({"model_structure", "model_power_balance"})
#: Checks of a model's M^-1: only models of structure ``port_hamiltonian`` have one.
MASS_CHECKS: frozenset[str] = frozenset({"model_conditioning"})
#: The checks of a system's declaration, which never evaluate its functions: they run
#: whatever shapes the functions return.
DECLARATION_CHECKS: frozenset[str] = frozenset({"declaration", "tasks", "parameters"})
Status = Literal["pass", "fail", "skip", "not run"]
#: Why a case of a system whose functions return the wrong shapes is not run.
NOT_RUN = (
    "the functions of system {system!r} return shapes its n and m do not declare "
    "(the declaration check fails)"
)


@dataclass(frozen=True)
class Case:
    """One check on one combination of plugins (names as registered)."""

    check: str
    system: str = ""
    controller: str | None = None
    backend: str | None = None
    experiment: str | None = None
    model: str | None = None

    @property
    def id(self) -> str:
        """``system[-controller|-model][-backend]``, e.g. ``torsional-oes-jax`` or
        ``torsional-neural_ph-torch``; an experiment kind's or a model's own case is its
        name."""
        parts = (self.system, self.controller, self.model, self.backend, self.experiment)
        return "-".join(part for part in parts if part)

    @property
    def test_name(self) -> str:
        """The pytest name, e.g. ``test_closed_loop[torsional-oes-jax]``."""
        return f"test_{self.check}[{self.id}]"


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one case: ``pass``, ``fail`` (with the reason), ``skip`` (why it does
    not apply) or ``not run`` (which failed check it depends on, and why)."""

    case: Case
    status: Status
    reason: str
    seconds: float


# -- how each scope runs ------------------------------------------------------------------
PlantCheck = Callable[[PortHamiltonian, str], None]


def _mass_inverse(ph: PortHamiltonian, label: str) -> None:
    system_checks.check_mass_inverse(ph, configurations(ph.system), label)


def _damping(ph: PortHamiltonian, label: str) -> None:
    system_checks.check_damping(ph, configurations(ph.system), label)


def _input_matrix(ph: PortHamiltonian, label: str) -> None:
    system_checks.check_input_matrix(ph, configurations(ph.system), label)


def _finite(ph: PortHamiltonian, label: str) -> None:
    system_checks.check_finite(ph, states(ph), label)


def _power_balance(ph: PortHamiltonian, label: str) -> None:
    z = states(ph)
    system_checks.check_power_balance(ph, z, inputs(z.shape[0], ph.m), label)


def _periodicity(ph: PortHamiltonian, label: str) -> None:
    system_checks.check_periodicity(ph, configurations(ph.system), label)


#: checks run on every plant (default and drawn parameters) of a system, per backend
PLANT_CHECKS: dict[str, PlantCheck] = {
    "mass_inverse_spd": _mass_inverse,
    "damping_psd": _damping,
    "input_matrix_rank": _input_matrix,
    "finite_gradient": _finite,
    "power_balance": _power_balance,
    "periodicity": _periodicity,
}

ModelCheck = Callable[[Any, Any, str], None]  # (bound model, true system, label)
#: checks run on every instance (initial and perturbed parameters) of a model on a system
MODEL_CHECKS: dict[str, ModelCheck] = {
    "model_dynamics": model_checks.check_dynamics,
    "model_structure": model_checks.check_structure,
    "model_power_balance": model_checks.check_power_balance,
}

#: check name -> (scope, what it verifies)
CHECKS: dict[str, tuple[Scope, str]] = {
    "declaration": (
        "system",
        "System subclass; n, m, angles, periodic, parameters, tasks; M^-1, V, g, D of the "
        "shapes n and m declare",
    ),
    "tasks": ("system", "task names, q* of length n, finite boxes low < high"),
    "parameters": ("system", "names, defaults inside U(low, high), reproducible valid draws"),
    "mass_inverse_spd": ("backend", "M^-1(q) symmetric positive definite"),
    "damping_psd": ("backend", "D(q) symmetric positive semidefinite"),
    "input_matrix_rank": ("backend", "g(q) of full column rank"),
    "finite_gradient": ("backend", "H, grad H and f(z, 0) finite"),
    "power_balance": ("backend", "dH/dt = u^T y - d, by autodiff and finite differences"),
    "periodicity": ("backend", "periodic flags match the 2 pi-periodicity of M^-1, V, g, D"),
    "energy_conservation": ("backend", "H conserved by rk4 with D = 0, u = 0"),
    "plant_batch": ("backend", "a batch of plants in one call equals each plant alone"),
    "backend_parity": ("parity", "the same rk4 rollout on every backend (float64)"),
    "controller_shapes": ("controller", "finite parameters, u (B, m), H_d (B,)"),
    "controller_determinism": ("controller", "same seed, same parameters; same inputs, same u"),
    "closed_loop": ("controller", "finite closed loop; dH_d/dt <= 0 when passive"),
    "sweep_run": ("sweep", "one tiny policy run as a sweep makes it, its report and figures"),
    "experiment_kind": (
        "experiment",
        "ExperimentOptions refusing unknown keys, every option described, a version, "
        "the kind given back by the module workers import",
    ),
    "model_declaration": (
        "model",
        "LearnedModel subclass; name, structure and its methods; Settings a frozen dataclass "
        "with defaults; make_settings",
    ),
    "model_parameters": (
        "model_system",
        "init_params a reproducible numpy tree; with_params, program_key",
    ),
    "model_parity": ("model_system", "the same f (and H) on every backend (float64)"),
    "model_conditioning": (
        "model_system",
        "M^-1 at the initial parameters of seeds "
        f"{', '.join(map(str, model_checks.CONDITION_SEEDS))}: largest over smallest "
        f"eigenvalue over the configurations < {model_checks.CONDITION_LIMIT:g}",
    ),
    "model_dynamics": ("model_backend", "f(z, u) (B, 2n) finite"),
    "model_structure": (
        "model_backend",
        "shapes of the structure's functions; M^-1 symmetric positive definite, D positive "
        "semidefinite",
    ),
    "model_power_balance": ("model_backend", "dH/dt = u^T y - d by autodiff, d >= 0"),
}


@cache
def _backend(factory: type[Backend]) -> Backend:
    """One float64 CPU instance per backend class."""
    return factory(dtype="float64")


def backend(registry: Registry, name: str) -> Backend:
    return _backend(registry.info("backend", name).factory)


def probe_backend(registry: Registry) -> Backend | None:
    """The backend the shapes of a system's functions are probed on: the reference backend
    if registered, else the first; None when there is none."""
    names = _reference_first(registry)
    return backend(registry, names[0]) if names else None


@cache
def _shape_failure(factory: type, chosen: Backend) -> str:
    """``system_checks.shape_failure`` of the system's default plant, kept per class; ""
    also when the plant cannot be made (the ``declaration`` case says why)."""
    try:
        return system_checks.shape_failure(factory(), chosen)
    except Exception:  # a declaration too broken to probe: no verdict on its shapes
        return ""


def require_shapes(factory: type, registry: Registry) -> None:
    """Raise ``NotRunError`` when the system's functions disagree with its n and m."""
    chosen = probe_backend(registry)
    failure = _shape_failure(factory, chosen) if chosen is not None else ""
    if failure:
        raise NotRunError(NOT_RUN.format(system=factory.name))


def _closed_loop_plant(factory: type) -> Plant:
    """The plant with drawn parameters (the default one when none has a distribution)."""
    return plants(factory, count=1)[-1]


def execute(case: Case, registry: Registry) -> None:
    """Run one case: returns, or raises ``ContractError``, ``NotApplicableError`` or what
    the plugin raised."""
    scope, _ = CHECKS[case.check]
    if scope == "experiment":
        check_experiment_kind(registry.info("experiment", case.experiment).factory)  # type: ignore[arg-type]
        return
    if scope in MODEL_SCOPES:
        _execute_model(case, registry)
        return
    factory = registry.info("system", case.system).factory
    if case.check not in DECLARATION_CHECKS:
        require_shapes(factory, registry)
    if case.check == "declaration":
        _declaration(factory, registry)
    elif case.check == "tasks":
        system_checks.check_tasks(factory)
    elif case.check == "parameters":
        system_checks.check_parameters(factory, plants(factory))
    elif case.check == "energy_conservation":
        system_checks.check_energy_conservation(factory(), backend(registry, case.backend))
    elif case.check == "plant_batch":
        system_checks.check_plant_batch(plants(factory), backend(registry, case.backend))
    elif case.check in PLANT_CHECKS:
        for plant in plants(factory):
            PLANT_CHECKS[case.check](
                PortHamiltonian(plant.system, backend(registry, case.backend)), plant.label
            )
    elif scope == "parity":
        names = registry.names("backend")
        if len(names) < 2:
            raise NotApplicableError(f"needs two backends, only {', '.join(names)} is registered")
        system_checks.check_backend_parity(factory(), [backend(registry, n) for n in names])
    else:
        _execute_controller(case, registry, factory)


def _declaration(factory: type, registry: Registry) -> None:
    """``declaration``: the class attributes, then the functions' shapes (on the probe
    backend, when one is registered)."""
    system_checks.check_declaration(factory)
    chosen = probe_backend(registry)
    if chosen is not None:
        system_checks.check_function_shapes(factory(), chosen)


def _execute_controller(case: Case, registry: Registry, system_factory: type) -> None:
    controller = registry.info("controller", case.controller).factory  # type: ignore[arg-type]
    refusal = getattr(controller, "refusal", None)
    reason = refusal(system_factory.n, system_factory.m) if callable(refusal) else None
    if reason is not None:
        raise NotApplicableError(reason)
    if case.check == "sweep_run":
        _execute_sweep(case, registry, system_factory)
        return
    chosen = backend(registry, case.backend)  # type: ignore[arg-type]
    if case.check == "closed_loop":
        plant = _closed_loop_plant(system_factory)
        ph = PortHamiltonian(plant.system, chosen)
        controller_checks.check_closed_loop(controller, ph, plant.label)
        return
    ph = PortHamiltonian(system_factory(), chosen)
    if case.check == "controller_shapes":
        controller_checks.check_shapes(controller, ph)
    else:
        controller_checks.check_determinism(controller, ph)


def _execute_model(case: Case, registry: Registry) -> None:
    """A model plugin's case: the class, or the model on the system's default plant."""
    factory = registry.info("model", case.model).factory  # type: ignore[arg-type]
    if case.check == "model_declaration":
        model_checks.check_declaration(factory)
        return
    require_shapes(registry.info("system", case.system).factory, registry)
    system = registry.info("system", case.system).factory()
    if case.check == "model_parameters":
        model_checks.check_parameters(factory, system)
        return
    names = _reference_first(registry)
    if case.check == "model_conditioning":
        if not names:
            raise NotApplicableError("needs a backend, none is registered")
        model_checks.check_mass_conditioning(factory, system, backend(registry, names[0]))
        return
    if case.check == "model_parity":
        if len(names) < 2:
            raise NotApplicableError(f"needs two backends, only {', '.join(names)} is registered")
        chosen = [backend(registry, n) for n in names]
        for instance in model_checks.instances(factory, system):
            model_checks.check_parity(instance, system, chosen)
        return
    chosen = backend(registry, case.backend)  # type: ignore[arg-type]
    for instance in model_checks.instances(factory, system):
        MODEL_CHECKS[case.check](model_checks.bound(instance.model, chosen), system, instance.label)


def _reference_first(registry: Registry) -> list[str]:
    """The registry's backends, the reference backend first if it is one of them."""
    names = registry.names("backend")
    return sorted(names, key=lambda name: name != REFERENCE_BACKEND)


def _installed(case: Case, registry: Registry) -> bool:
    """Whether the case's system, controller and backend are the installed plugins of those
    names (the ones a sweep looks up in ``default_registry``)."""
    installed = default_registry()
    named = (("system", case.system), ("controller", case.controller), ("backend", case.backend))
    return all(
        name in installed.names(kind)  # type: ignore[arg-type]
        and installed.info(kind, name).factory is registry.info(kind, name).factory  # type: ignore[arg-type]
        for kind, name in named
    )


def _execute_sweep(case: Case, registry: Registry, system_factory: type) -> None:
    """``sweep_run``: a sweep looks its plugins up in the installed ones."""
    if not _installed(case, registry):
        raise NotApplicableError("a sweep runs the installed plugins (default_registry) only")
    from phbench.testing.sweep_run import check_sweep_run

    check_sweep_run(system_factory, case.controller, case.backend)  # type: ignore[arg-type]


def run_case(case: Case, registry: Registry) -> CheckResult:
    """``execute`` with its outcome recorded; nothing a plugin raises escapes."""
    start = time.perf_counter()
    try:
        execute(case, registry)
        status: Status = "pass"
        reason = ""
    except NotApplicableError as error:
        status, reason = "skip", str(error)
    except NotRunError as error:
        status, reason = "not run", str(error)
    except (ContractError, ShapeError) as error:  # a ShapeError's line names the plugin
        status, reason = "fail", str(error)
    except Exception as error:  # a plugin that raises fails its check, naming where
        status, reason = "fail", raised(error)
    return CheckResult(case, status, reason, time.perf_counter() - start)


# -- the matrix ---------------------------------------------------------------------------
def involved(case: Case, registry: Registry) -> set[str]:
    """The plugins a case exercises (a parity case exercises every backend); a model's case
    is the model's (the system and backends it runs on are the fixtures)."""
    if CHECKS[case.check][0] in MODEL_SCOPES:
        return {case.model}  # type: ignore[arg-type]
    names = {case.system, case.controller, case.backend, case.experiment} - {None, ""}
    if CHECKS[case.check][0] == "parity":
        names |= set(registry.names("backend"))
    return names  # type: ignore[return-value]


def matrix_registry(
    registry: Registry, under_test: Collection[str] | None, *, installed: bool = False
) -> Registry:
    """The plugins a contract matrix spans. For named plugins under test: the built-ins
    (``BUILTIN_DISTRIBUTION``) and the plugins of the distributions that hold the named ones,
    so a package is checked against what phbench ships and what it ships itself, with the
    same cases whatever else is installed. Every registered plugin when ``installed`` or
    when nothing is named."""
    if installed or under_test is None:
        return registry
    return registry.restricted({BUILTIN_DISTRIBUTION, *registry.distributions_of(under_test)})


def contract_cases(registry: Registry, under_test: Collection[str] | None = None) -> list[Case]:
    """Every case over the registry's systems x controllers x backends (x models) that
    involves at least one plugin named in ``under_test`` (every case when it is None). A
    ``sweep`` case pairs a system and a controller, a ``model_backend`` case a system and a
    model, on the backends ``sweep_backends`` picks."""
    backends, controllers = registry.names("backend"), registry.names("controller")
    models = registry.names("model")
    by_scope: dict[Scope, list[str]] = {}
    for name, (scope, _) in CHECKS.items():
        by_scope.setdefault(scope, []).append(name)
    cases: list[Case] = [
        Case(check, model=model) for model in models for check in by_scope["model"]
    ]
    for system in registry.names("system"):
        cases += [Case(check, system) for check in by_scope["system"] + by_scope["parity"]]
        cases += [Case(check, system, backend=b) for b in backends for check in by_scope["backend"]]
        cases += [
            Case(check, system, controller, b)
            for controller in controllers
            for b in backends
            for check in by_scope["controller"]
        ]
        cases += [
            Case(check, system, controller, b)
            for controller in controllers
            for b in sweep_backends(backends, under_test)
            for check in by_scope["sweep"]
        ]
        for model in models:
            structure = registry.model(model).structure
            energy = structure != "vector_field"
            cases += [
                Case(check, system, model=model)
                for check in by_scope["model_system"]
                if structure == "port_hamiltonian" or check not in MASS_CHECKS
            ]
            cases += [
                Case(check, system, model=model, backend=b)
                for b in sweep_backends(backends, under_test)
                for check in by_scope["model_backend"]
                if energy or check not in ENERGY_CHECKS
            ]
    cases += [
        Case(check, experiment=kind)
        for kind in registry.names("experiment")
        for check in by_scope["experiment"]
    ]
    if under_test is None:
        return cases
    wanted = set(under_test)
    return [case for case in cases if involved(case, registry) & wanted]


def sweep_backends(backends: list[str], under_test: Collection[str] | None) -> list[str]:
    """The backends of the ``sweep`` and ``model_backend`` cases: the backends named in
    ``under_test``, else one, the reference backend (also for ``under_test`` None: a run
    costs seconds, a JAX one tens of seconds of compiling, every backend's other checks run
    anyway, and ``model_parity`` compares a model on every backend)."""
    tested = [b for b in backends if under_test is not None and b in under_test]
    if tested or not backends:
        return tested
    return [REFERENCE_BACKEND if REFERENCE_BACKEND in backends else backends[0]]
