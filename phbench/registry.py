"""The plugin registry: discovery through entry points, one table of every plugin.

Plugins are modules listed in the entry-point group ``phbench``. Loading one imports it and
registers it with a pluggy ``PluginManager``; the registry then calls each plugin's hooks
and records every factory it returns under its kind and name.

Environment variables (for tests and for users with a broken plugin):

- ``PHBENCH_DISABLE_PLUGIN_AUTOLOAD=1``: load no entry points at all;
- ``PHBENCH_PLUGINS=planar,torch``: load only the entry points with these names.
"""

from __future__ import annotations

import importlib.metadata as metadata
import os
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from typing import Any, Literal

import pluggy

from phbench import _hookspecs
from phbench.errors import PluginError

Kind = Literal["system", "controller", "backend"]
KINDS: tuple[Kind, ...] = ("system", "controller", "backend")
_HOOK_OF_KIND: dict[Kind, str] = {
    "system": "phbench_systems",
    "controller": "phbench_controllers",
    "backend": "phbench_backends",
}
DISABLE_AUTOLOAD_ENV = "PHBENCH_DISABLE_PLUGIN_AUTOLOAD"
ONLY_PLUGINS_ENV = "PHBENCH_PLUGINS"
#: The backend plugin that certificates and figures recompute on (``Registry.reference_backend``),
#: whatever backend a run used; the one place that names it.
REFERENCE_BACKEND = "torch"


class PluginLoadWarning(UserWarning):
    """A plugin failed to import or to answer its hooks; the others still load."""


@dataclass(frozen=True)
class PluginInfo:
    """One factory a plugin provides.

    Attributes:
        kind: ``system``, ``controller`` or ``backend``.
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
        self.failed: list[str] = []

    # -- loading ------------------------------------------------------------------------
    def load_entry_points(self, only: Iterable[str] | None = None) -> None:
        """Import every entry point of the group ``phbench`` (or only the named ones).

        A plugin that raises on import is named in a ``PluginLoadWarning`` and skipped.
        """
        wanted = None if only is None else set(only)
        for entry_point in metadata.entry_points(group=_hookspecs.ENTRY_POINT_GROUP):
            if wanted is not None and entry_point.name not in wanted:
                continue
            dist = entry_point.dist
            dist_name = dist.metadata["Name"] if dist is not None else "unknown distribution"
            version = dist.version if dist is not None else "unknown"
            try:
                module = entry_point.load()
            except Exception as exc:  # a broken plugin must not stop the others
                self._warn(f"entry point {entry_point.name!r} of {dist_name}", exc)
                continue
            self.register(module, entry_point.name, dist_name, version)

    def register(
        self, plugin: object, source: str, distribution: str = "local", version: str = "-"
    ) -> None:
        """Register one plugin object and record the factories its hooks return."""
        if self._manager.is_registered(plugin):
            return
        self._manager.register(plugin, name=source)
        self._origin[source] = (distribution, version)
        for kind in KINDS:
            hook = getattr(self._manager.hook, _HOOK_OF_KIND[kind])
            for impl in hook.get_hookimpls():
                if impl.plugin_name == source:
                    self._collect(kind, impl.function, source)

    def _collect(self, kind: Kind, hook_function: Any, source: str) -> None:
        distribution, version = self._origin[source]
        try:
            factories = list(hook_function() or [])
        except Exception as exc:
            self._warn(f"entry point {source!r} of {distribution}", exc)
            return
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

    def _warn(self, what: str, exc: BaseException) -> None:
        message = f"phbench: plugin {what} failed to load ({type(exc).__name__}: {exc})"
        self.failed.append(message)
        warnings.warn(message, PluginLoadWarning, stacklevel=3)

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

    def system(self, name: str, **parameters: float) -> Any:
        """Instantiate the system ``name`` with parameter overrides."""
        return self.info("system", name).factory(**parameters)

    def backend(self, name: str, **options: Any) -> Any:
        """Instantiate the backend ``name`` (e.g. ``dtype="float64"``)."""
        return self.info("backend", name).factory(**options)

    def reference_backend(self) -> Any:
        """The reference backend ``REFERENCE_BACKEND`` in float64 on the CPU, where results that
        must not depend on a run's backend are computed (certificates, figures)."""
        return self.backend(REFERENCE_BACKEND, dtype="float64", device="cpu")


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
