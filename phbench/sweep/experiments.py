"""Experiment kinds: what one run of a sweep does.

An experiment kind has a name, a pydantic model of its options (the ``base.options`` of a
sweep config, validated before anything runs) and a function ``run(spec)`` that takes a
fully resolved run spec (a plain dict, see ``phbench.sweep.expand``) and returns an
``ExperimentResult``. Kinds register with the ``experiment`` decorator when their module is
imported; the built-in modules are imported on first lookup, and a config may name the
module of a project-local kind (``experiment: {kind: mine, module: mypackage.kinds}``).

A run that raises becomes a ``failed`` row of the ``runs`` table; a run that returns
``status="diverged"`` a ``diverged`` one. Every random draw must come from ``spec["seed"]``
so that a rerun gives the same tables.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict

from phbench.errors import PhbenchError, PluginError

if TYPE_CHECKING:
    import pandas as pd

Spec = dict[str, Any]
Status = Literal["ok", "diverged"]

#: Modules that define the built-in kinds; imported on first lookup.
BUILTIN_MODULES: tuple[str, ...] = (
    "phbench.sweep.simulate_kind",
    "phbench.sweep.policy_kind",
    "phbench.sweep.colearn_kind",
    "phbench.sweep.fit_kind",
)


class OptionError(PhbenchError):
    """A bad option found by ``ExperimentOptions.check``; ``key`` is its dotted name."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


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
    """

    name: str
    options: type[ExperimentOptions]
    run: Callable[[Spec], ExperimentResult]
    version: str
    doc: str = ""

    @property
    def module(self) -> str:
        """The module a worker process imports to find this kind."""
        return self.run.__module__

    def parse_options(self, spec: Spec) -> Any:
        """The options model of a resolved spec."""
        return self.options.model_validate(spec["experiment"]["options"])


_KINDS: dict[str, ExperimentKind] = {}


def experiment(
    name: str, *, options: type[ExperimentOptions], version: str = "1", doc: str = ""
) -> Callable[[Callable[[Spec], ExperimentResult]], Callable[[Spec], ExperimentResult]]:
    """Decorator: register ``run(spec) -> ExperimentResult`` as the experiment kind ``name``."""

    def register(run: Callable[[Spec], ExperimentResult]) -> Callable[[Spec], ExperimentResult]:
        existing = _KINDS.get(name)
        if existing is not None and existing.module != run.__module__:
            raise PluginError(
                f"duplicate experiment kind {name!r}: defined in {existing.module} "
                f"and in {run.__module__}"
            )
        _KINDS[name] = ExperimentKind(name, options, run, version, doc or (run.__doc__ or ""))
        return run

    return register


def _load(module: str | None = None) -> None:
    for path in (*BUILTIN_MODULES, *([module] if module else [])):
        try:
            importlib.import_module(path)
        except ImportError as error:
            raise PluginError(f"cannot import experiment module {path!r} ({error})") from None


def get_kind(name: str, module: str | None = None) -> ExperimentKind:
    """The kind ``name``, importing the built-in modules and ``module`` first."""
    _load(module)
    try:
        return _KINDS[name]
    except KeyError:
        known = ", ".join(sorted(_KINDS)) or "none"
        raise PluginError(f"unknown experiment kind {name!r} (known: {known})") from None


def kind_names() -> list[str]:
    """Every registered kind, after importing the built-in modules."""
    _load()
    return sorted(_KINDS)
