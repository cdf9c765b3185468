"""The plugin registry: discovery through entry points, one table of every plugin.

Plugins are modules listed in the entry-point group ``phbench``. Loading one imports it and
registers it with a pluggy ``PluginManager``; the registry then calls each plugin's hooks
and records every factory it returns under its kind and name. An entry point that provides
no factory (it fails to import, its hook raises, it names a class or a function instead of
a module, or its hooks lack ``@phbench.hookimpl``) is recorded in ``Registry.problems`` with
the reason and named in a ``PluginLoadWarning``, once per process.

Environment variables (for tests and for users with a broken plugin):

- ``PHBENCH_DISABLE_PLUGIN_AUTOLOAD=1``: load no entry points at all;
- ``PHBENCH_PLUGINS=planar,torch``: load only the entry points with these names (the
  built-in experiment kinds are entry points too: ``PHBENCH_PLUGINS=planar,torch,policy``
  to sweep policy runs).
"""

from __future__ import annotations

import importlib
import importlib.metadata as metadata
import inspect
import os
import re
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from typing import Any, Literal

import pluggy

from phbench import _hookspecs
from phbench.errors import PluginError

Kind = Literal["system", "controller", "backend", "model", "experiment"]
KINDS: tuple[Kind, ...] = ("system", "controller", "backend", "model", "experiment")
_HOOK_OF_KIND: dict[Kind, str] = {
    "system": "phbench_systems",
    "controller": "phbench_controllers",
    "backend": "phbench_backends",
    "model": "phbench_models",
    "experiment": "phbench_experiments",
}
DISABLE_AUTOLOAD_ENV = "PHBENCH_DISABLE_PLUGIN_AUTOLOAD"
ONLY_PLUGINS_ENV = "PHBENCH_PLUGINS"
#: The backend plugin that certificates and figures recompute on (``Registry.reference_backend``),
#: whatever backend a run used; the one place that names it.
REFERENCE_BACKEND = "torch"
#: The model plugin that a run learns unless it names one (``model:``); the one place that
#: names it.
DEFAULT_MODEL = "neural_ph"
#: The distribution of phbench itself, which holds the built-in plugins.
BUILTIN_DISTRIBUTION = "phbench"


def distribution_key(name: str) -> str:
    """A distribution's name as packaging compares it (``Phbench_Duffing`` ->
    ``phbench-duffing``)."""
    return re.sub(r"[-_.]+", "-", name).lower()


class PluginLoadWarning(UserWarning):
    """An entry point provides no plugin (see ``Registry.problems``); the others still load."""


#: The warnings already given in this process: a registry is loaded per command, test and
#: worker, and each problem is said once.
_WARNED: set[str] = set()


@dataclass(frozen=True)
class PluginInfo:
    """One factory a plugin provides.

    Attributes:
        kind: ``system``, ``controller``, ``backend``, ``model`` or ``experiment``.
        name: the factory's unique name within its kind.
        factory: the class to instantiate.
        source: the entry point (or registration name) that provided it.
        distribution: the installed distribution that holds the entry point.
        version: that distribution's version.
    """

    kind: Kind
    name: str
    factory: type[Any]
    source: str
    distribution: str
    version: str

    @property
    def origin(self) -> str:
        return f"entry point {self.source!r} of {self.distribution} {self.version}"


class Registry:
    """Every plugin of every kind, by name."""

    def __init__(self) -> None:
        self._manager = pluggy.PluginManager(_hookspecs.PROJECT)
        self._manager.add_hookspecs(_hookspecs)
        self._origin: dict[str, tuple[str, str]] = {}
        self._plugins: dict[Kind, dict[str, PluginInfo]] = {kind: {} for kind in KINDS}
        #: entry-point name -> why it provides no plugin (a phrase naming it and its
        #: distribution)
        self.problems: dict[str, str] = {}

    # -- loading ------------------------------------------------------------------------
    def load_entry_points(self, only: Iterable[str] | None = None) -> None:
        """Import every entry point of the group ``phbench`` (or only the named ones).

        One that provides no plugin is recorded in ``problems`` and skipped.
        """
        wanted = None if only is None else set(only)
        for entry_point in metadata.entry_points(group=_hookspecs.ENTRY_POINT_GROUP):
            if wanted is not None and entry_point.name not in wanted:
                continue
            dist = entry_point.dist
            dist_name = dist.metadata["Name"] if dist is not None else "unknown distribution"
            version = dist.version if dist is not None else "unknown"
            try:
                loaded = entry_point.load()
            except Exception as exc:  # a broken plugin must not stop the others
                self._failed(entry_point.name, dist_name, version, exc)
                continue
            self.register(loaded, entry_point.name, dist_name, version)

    def register(
        self, plugin: object, source: str, distribution: str = "local", version: str = "-"
    ) -> None:
        """Register one plugin object and record the factories its hooks return."""
        if self._manager.is_registered(plugin):
            return
        try:
            self._manager.register(plugin, name=source)
        except (pluggy.PluginValidationError, ValueError) as exc:  # a bad hook, a taken name
            self._failed(source, distribution, version, exc)
            return
        self._origin[source] = (distribution, version)
        hooks = [
            (kind, impl)
            for kind in KINDS
            for impl in getattr(self._manager.hook, _HOOK_OF_KIND[kind]).get_hookimpls()
            if impl.plugin_name == source
        ]
        provided = sum(self._collect(kind, impl.function, source) for kind, impl in hooks)
        if not provided and source not in self.problems:
            self._problem(
                source,
                f"{_origin(source, distribution, version)} provides no system, controller, "
                f"backend, model or experiment kind: "
                f"{_why_empty(plugin, source, marked=bool(hooks))}",
            )

    def register_module(self, path: str) -> None:
        """Import the module ``path`` and register it (a project-local plugin that no entry
        point lists, named by a sweep config); a module already registered is left alone."""
        try:
            module = importlib.import_module(path)
        except ImportError as error:
            raise PluginError(f"cannot import plugin module {path!r} ({error})") from None
        self.register(module, path)

    def _collect(self, kind: Kind, hook_function: Any, source: str) -> int:
        """Record the factories of one hook; returns how many it gave."""
        distribution, version = self._origin[source]
        try:
            factories = list(hook_function() or [])
        except Exception as exc:
            self._failed(source, distribution, version, exc)
            return 0
        for factory in factories:
            name = getattr(factory, "name", None)
            if not isinstance(name, str) or not name:
                raise PluginError(
                    f"{kind} factory {factory!r} from {source!r} has no string attribute 'name'"
                )
            info = PluginInfo(kind, name, factory, source, distribution, version)
            existing = self._plugins[kind].get(name)
            if existing is not None:
                raise PluginError(
                    f"duplicate {kind} name {name!r}: provided by {existing.origin} "
                    f"and by {info.origin}"
                )
            self._plugins[kind][name] = info
        return len(factories)

    def _failed(self, source: str, distribution: str, version: str, exc: BaseException) -> None:
        origin = _origin(source, distribution, version)
        self._problem(source, f"{origin} failed to load ({type(exc).__name__}: {exc})")

    def _problem(self, source: str, problem: str) -> None:
        """Record why the entry point ``source`` provides no plugin; warn once per process."""
        self.problems[source] = problem
        message = f"phbench: {problem}"
        if message not in _WARNED:
            _WARNED.add(message)
            warnings.warn(message, PluginLoadWarning, stacklevel=4)

    # -- lookup -------------------------------------------------------------------------
    def names(self, kind: Kind) -> list[str]:
        return sorted(self._plugins[kind])

    def info(self, kind: Kind, name: str) -> PluginInfo:
        try:
            return self._plugins[kind][name]
        except KeyError:
            known = ", ".join(self.names(kind)) or "none"
            raise PluginError(f"unknown {kind} {name!r} (known: {known})") from None

    def all(self) -> list[PluginInfo]:
        return [self._plugins[kind][name] for kind in KINDS for name in self.names(kind)]

    def distributions_of(self, names: Iterable[str]) -> set[str]:
        """The distributions (``distribution_key``) that hold the plugins ``names``, of any
        kind."""
        wanted = set(names)
        return {distribution_key(info.distribution) for info in self.all() if info.name in wanted}

    def restricted(self, distributions: Iterable[str]) -> Registry:
        """A registry of this one's plugins that come from ``distributions`` only (the same
        factories and load problems; nothing is imported again)."""
        wanted = {distribution_key(name) for name in distributions}
        view = Registry.__new__(Registry)
        view._manager, view._origin, view.problems = self._manager, self._origin, self.problems
        view._plugins = {
            kind: {
                name: info
                for name, info in table.items()
                if distribution_key(info.distribution) in wanted
            }
            for kind, table in self._plugins.items()
        }
        return view

    def system(self, name: str, **parameters: float) -> Any:
        """Instantiate the system ``name`` with parameter overrides."""
        return self.info("system", name).factory(**parameters)

    def backend(self, name: str, **options: Any) -> Any:
        """Instantiate the backend ``name`` (e.g. ``dtype="float64"``)."""
        return self.info("backend", name).factory(**options)

    def model(self, name: str) -> Any:
        """The model plugin class ``name`` (a ``phbench.LearnedModel`` subclass)."""
        return self.info("model", name).factory

    def reference_backend(self) -> Any:
        """The reference backend ``REFERENCE_BACKEND`` in float64 on the CPU, where results that
        must not depend on a run's backend are computed (certificates, figures)."""
        return self.backend(REFERENCE_BACKEND, dtype="float64", device="cpu")


def _origin(source: str, distribution: str, version: str) -> str:
    return f"entry point {source!r} of {distribution} {version}"


def _why_empty(plugin: object, source: str, *, marked: bool) -> str:
    """The likely mistake behind an entry point whose object registered no factory."""
    if marked:
        return "its hooks return no classes"
    hooks = tuple(_HOOK_OF_KIND.values())
    if inspect.isclass(plugin) or inspect.isroutine(plugin):
        what = "class" if inspect.isclass(plugin) else "function"
        module = getattr(plugin, "__module__", "the module")
        return (
            f"it names the {what} {getattr(plugin, '__qualname__', plugin)!r}, not the "
            f'module that holds the hooks (write {source} = "{module}")'
        )
    unmarked = [name for name in hooks if callable(getattr(plugin, name, None))]
    if unmarked:
        verb = "lacks" if len(unmarked) == 1 else "lack"
        return f"{' and '.join(unmarked)} {verb} the @phbench.hookimpl marker"
    return f"it defines none of the hooks {', '.join(hooks)}"


def load_registry() -> Registry:
    """A fresh registry loaded from the installed entry points, honouring the env vars."""
    registry = Registry()
    if os.environ.get(DISABLE_AUTOLOAD_ENV, "").strip() not in ("", "0"):
        return registry
    only = os.environ.get(ONLY_PLUGINS_ENV)
    names = None if only is None else [part.strip() for part in only.split(",") if part.strip()]
    registry.load_entry_points(names)
    return registry


@cache
def default_registry() -> Registry:
    """The process-wide registry, loaded once on first use."""
    return load_registry()
