"""What an experiment kind is: what one run of a sweep (or of a single-run command) does.

An experiment kind has a name, a pydantic model of its options (the ``base.options`` of a
sweep config, validated before anything runs) and a function ``run(spec)`` that takes a
fully resolved run spec (a plain dict, see ``phbench.sweep.expand``) and returns an
``ExperimentResult``; ``resolve(spec)`` gives the system, task and backend it runs on. The
``experiment`` decorator declares a run function a kind; kinds are plugins like systems,
controllers and backends: a module's ``phbench_experiments`` hook returns them and an entry
point of the group ``phbench`` lists the module (the built-in kinds ``simulate``, ``fit``,
``policy`` and ``colearn`` too, ``phbench.experiments.*``). A config may also name the
module of a project-local kind that no entry point lists
(``experiment: {kind: mine, module: mypackage.kinds}``); it is registered on first use.

A run that raises becomes a ``failed`` row of the ``runs`` table; a run that returns
``status="diverged"`` a ``diverged`` one. Every random draw must come from ``spec["seed"]``
so that a rerun gives the same tables.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict

from phbench.errors import PhbenchError, PluginError

if TYPE_CHECKING:
    import pandas as pd

Spec = dict[str, Any]
Status = Literal["ok", "diverged"]


class OptionError(PhbenchError):
    """A bad option found by ``ExperimentOptions.check``; ``key`` is its dotted name."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


def model_check(name: str, choose: Callable[[], Any], options: tuple[str, ...] = ()) -> str:
    """The structure of the model plugin ``name``; an ``OptionError`` naming ``model`` when
    it is unknown, and when ``choose()`` (its settings) fails the option among ``options``
    that the error names first (``'damping': ...``), else ``model_options``."""
    from phbench.registry import default_registry

    try:
        structure: str = default_registry().model(name).structure
    except PhbenchError as error:
        raise OptionError("model", str(error)) from None
    try:
        choose()
    except PhbenchError as error:
        named = [key for key in options if str(error).startswith(f"{key!r}:")]
        raise OptionError(named[0] if named else "model_options", str(error)) from None
    return structure


#: Names an option may not have: the arguments of every single-run command
#: (``phbench.cli.single_run``) that set a run's system, task, backend, seed and store.
RESERVED_OPTION_NAMES = frozenset(
    {"system", "task", "param", "backend", "dtype", "device", "seed", "results", "name"}
)


class ExperimentOptions(BaseModel):
    """Base class of the options model of a kind: strict types, unknown keys rejected.

    Every option, at its default or not, enters a run's spec and so its run id
    (``spec_options``), except the options named in ``LATER_OPTIONS``: options added to a
    kind after runs of it were archived, whose default reproduces what the kind did before
    they existed. Left out of the spec while at their default, they keep the run ids (and
    the archive) of those runs valid; set to anything else, they enter it.
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)
    LATER_OPTIONS: ClassVar[frozenset[str]] = frozenset()

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        reserved = sorted(RESERVED_OPTION_NAMES & set(cls.model_fields))
        if reserved:
            raise PluginError(
                f"{cls.__name__}: option names {reserved} are reserved for the run's "
                "system, task, backend, seed and store"
            )

    def spec_options(self) -> dict[str, Any]:
        """The options as they enter the run spec (JSON values; see the class)."""
        dumped = self.model_dump(mode="json")
        defaults = {
            name: type(self).model_fields[name].get_default(call_default_factory=True)
            for name in self.LATER_OPTIONS
        }
        return {
            key: value
            for key, value in dumped.items()
            if key not in defaults or value != defaults[key]
        }

    def check(self, system: Any, task: Any) -> None:
        """Checks of the options against the run's system class and task that a field
        validator cannot make (plugin names inside options, applicability); raise a
        ``PhbenchError`` naming the problem. ``phbench validate`` and ``sweep`` call it for
        every run before anything runs. Raise ``OptionError`` to name the option.
        Default: nothing to check."""

    def check_backend(self, backend: Any) -> None:
        """Checks of the options against the run's backend class (its traits, e.g.
        ``supports_checkpoint_steps``), called where ``check`` is; raise ``OptionError``
        naming the option. Default: nothing to check."""

    def unused_options(self) -> dict[str, str]:
        """The options this run does not read (given its other options), each with why. A
        sweep refuses two runs that differ only in such options and an option of its base
        that no run reads (``phbench.sweep.expand``), so that two run ids never compute the
        same thing. Default: every option is read."""
        return {}


def read_options(model: type[ExperimentOptions], options: dict[str, Any]) -> dict[str, Any]:
    """``options`` less those a run of them would not read
    (``unused_options``): one set of sizes applied to any controller, as the contract kit
    does, without the options a sweep refuses."""
    unused = model.model_validate(options).unused_options()
    return {key: value for key, value in options.items() if key not in unused}


@dataclass
class ExperimentResult:
    """What a run returns.

    Attributes:
        tables: table name -> tidy DataFrame (the store adds a ``run_id`` column).
        metrics: summary numbers for the ``runs`` table (columns ``metric.<name>``).
        status: ``ok``, or ``diverged`` when the run ran but its numbers blew up.
        message: why it diverged (or any note), stored in the ``error`` column.
    """

    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    status: Status = "ok"
    message: str = ""


@dataclass(frozen=True)
class ExperimentKind:
    """A registered kind: ``run(spec)`` with options validated by ``options``.

    Attributes:
        version: enters every run's hash; bump it when the kind's results change.
        doc: what one run does (its first line is the command's help).
        command: the name of the ``phbench`` subcommand that makes one run of this kind
            (``phbench.cli.single_run``), or None for none.
    """

    name: str
    options: type[ExperimentOptions]
    run: Callable[[Spec], ExperimentResult]
    version: str
    doc: str = ""
    command: str | None = None

    @property
    def module(self) -> str:
        """The module a worker process imports to find this kind."""
        return self.run.__module__

    def parse_options(self, spec: Spec) -> Any:
        """The options model of a resolved spec."""
        return self.options.model_validate(spec["experiment"]["options"])


#: The attribute under which ``experiment`` attaches a kind to its run function.
KIND_ATTRIBUTE = "experiment_kind"


def experiment(
    name: str,
    *,
    options: type[ExperimentOptions],
    version: str = "1",
    doc: str = "",
    command: str | None = None,
) -> Callable[[Callable[[Spec], ExperimentResult]], Callable[[Spec], ExperimentResult]]:
    """Decorator: make ``run(spec) -> ExperimentResult`` the experiment kind ``name``
    (``kind_of(run)``), which the module's ``phbench_experiments`` hook returns; with
    ``command``, ``phbench COMMAND`` makes one run of it."""

    def declare(run: Callable[[Spec], ExperimentResult]) -> Callable[[Spec], ExperimentResult]:
        kind = ExperimentKind(name, options, run, version, doc or (run.__doc__ or ""), command)
        setattr(run, KIND_ATTRIBUTE, kind)
        return run

    return declare


def kind_of(run: Callable[[Spec], ExperimentResult]) -> ExperimentKind:
    """The experiment kind that ``@experiment`` declared on the function ``run``."""
    kind = getattr(run, KIND_ATTRIBUTE, None)
    if not isinstance(kind, ExperimentKind):
        raise PluginError(f"{run!r} is not declared with @phbench.experiments.base.experiment")
    return kind


def get_kind(name: str, module: str | None = None) -> ExperimentKind:
    """The experiment kind ``name`` of the registry (kinds are plugins, found through the
    ``phbench_experiments`` hook), after registering the module ``module`` when a config
    names one (a project-local kind that no entry point lists)."""
    from phbench.registry import default_registry

    registry = default_registry()
    if module is not None:
        registry.register_module(module)
    try:
        return registry.info("experiment", name).factory
    except PluginError:
        known = ", ".join(registry.names("experiment")) or "none"
        raise PluginError(f"unknown experiment kind {name!r} (known: {known})") from None


def kind_names() -> list[str]:
    """Every registered experiment kind."""
    from phbench.registry import default_registry

    return default_registry().names("experiment")


def resolve(spec: Spec) -> tuple[Any, Any, Any]:
    """(system, task, backend) of a resolved run spec: the system plugin at the spec's
    parameters, its task and the backend plugin with the spec's dtype and device."""
    from phbench.registry import default_registry

    registry = default_registry()
    system = registry.system(spec["system"]["name"], **spec["system"]["parameters"])
    backend = registry.backend(
        spec["backend"]["name"], dtype=spec["backend"]["dtype"], device=spec["backend"]["device"]
    )
    return system, system.task(spec["task"]), backend
