"""Plugins of a test module in the process-wide registry for a block of code (importable as
``in_process_plugins`` with tests/ on the path): for in-process sweeps, reports and plots
of a test plant, without installing a distribution."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

from phbench import default_registry


@contextmanager
def registered(module: ModuleType, distribution: str, version: str = "0") -> Iterator[None]:
    """The hooks of ``module`` in ``phbench.default_registry()`` while the block runs, as
    the distribution ``distribution``; afterwards the registry is loaded afresh from the
    installed entry points (without them) on next use."""
    default_registry().register(module, module.__name__, distribution, version)
    try:
        yield
    finally:
        default_registry.cache_clear()
