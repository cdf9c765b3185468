"""Contract checks of an experiment-kind plugin (``phbench.experiments.base``).

A kind is checked for what a sweep relies on before it runs anything: an
``ExperimentKind`` whose options model is an ``ExperimentOptions`` (unknown keys refused,
so a misspelt option is a validation error, not a silently ignored one) with a description
for every option (the docs' option tables are made from them), ``LATER_OPTIONS`` that name
options of the model, a version string (it enters every run id), and a module that gives
the kind back through its ``phbench_experiments`` hook (pool and Dask workers import the
kind by its module). What a run of the kind computes is for the kind's own tests.
"""

from __future__ import annotations

import importlib
from typing import Any

from phbench.experiments.base import ExperimentKind, ExperimentOptions
from phbench.testing.failures import ContractError


def check_experiment_kind(kind: Any) -> None:
    """Raise ``ContractError`` naming the first broken part of the experiment kind."""
    if not isinstance(kind, ExperimentKind):
        raise ContractError(f"{kind!r} is not an ExperimentKind (declare it with @experiment)")
    options = kind.options
    if not (isinstance(options, type) and issubclass(options, ExperimentOptions)):
        raise ContractError(f"kind {kind.name!r}: options {options!r} is no ExperimentOptions")
    if options.model_config.get("extra") != "forbid":
        raise ContractError(f"kind {kind.name!r}: its options accept unknown keys")
    fields = options.model_fields
    undocumented = [name for name, field in fields.items() if not field.description]
    if undocumented:
        raise ContractError(f"kind {kind.name!r}: options without a description: {undocumented}")
    unknown = sorted(options.LATER_OPTIONS - set(fields))
    if unknown:
        raise ContractError(f"kind {kind.name!r}: LATER_OPTIONS names no option: {unknown}")
    if not isinstance(kind.version, str) or not kind.version:
        raise ContractError(f"kind {kind.name!r}: version must be a non-empty string")
    module = importlib.import_module(kind.module)
    hook = getattr(module, "phbench_experiments", None)
    given = [item.name for item in hook()] if callable(hook) else []
    if kind.name not in given:
        raise ContractError(
            f"kind {kind.name!r}: its module {kind.module}, which workers import, "
            "does not return it from phbench_experiments"
        )
