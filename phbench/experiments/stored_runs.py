"""Finished runs of the ``policy`` and ``colearn`` kinds rebuilt from a results store, and the
tables computed from them afterwards (``phbench certify``, ``phbench robust``, the report's
certificate maps).

A run's spec is its ``runs`` row (the flat columns of ``phbench.sweep.worker.spec_columns``,
JSON for lists); its controller parameters, and a learned model's, are the ``parameters``
table (``phbench.experiments.figure_data``). From them:

- ``run_certificate``: the stability certificate, computed by the run's experiment kind
  (``certificate_table`` of ``policy`` and ``colearn``) exactly as at the end of a run; with
  ``states``, on the run's own certificate settings (``certificate_settings``) with that
  many sublevel states (``phbench.certify.DomainSettings.states``) instead;
- ``run_robust_episodes``: the policy scored over ``plants`` plants drawn from the system's
  distribution, one per test state, with u computed on the run's design model, exactly as
  option ``robust_plants`` does at the end of a run
  (``phbench.policy.evaluation.evaluate_on_sampled_plants``, on the run's own backend and
  test settings).

Storing them is the store's (``phbench.sweep.backfill``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd

from phbench.dotted import set_dotted
from phbench.errors import PhbenchError
from phbench.experiments.base import get_kind, resolve
from phbench.experiments.figure_data import parameter_tree

SPEC_PREFIXES = ("system.", "task", "backend.", "experiment.", "seed")


class RunFolders(Protocol):
    """Where a results store keeps each run's tables (``phbench.sweep.store.Store``)."""

    def run_folder(self, run_id: str) -> Path: ...


def _plain(value: Any) -> Any:
    """numpy scalars as Python values; JSON text of lists back to lists."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, str) and value.startswith("["):
        return json.loads(value)
    return value


def spec_of(row: pd.Series) -> dict[str, Any]:
    """The nested resolved spec of a ``runs`` row (None values left out)."""
    spec: dict[str, Any] = {}
    for key, value in row.items():
        name = str(key)
        if name.startswith(SPEC_PREFIXES) and value is not None and not _missing(value):
            set_dotted(spec, name, _plain(value))
    return spec


def _missing(value: Any) -> bool:
    return isinstance(value, float) and np.isnan(value)


class StoredResult:
    """What ``certificate_table`` reads of a finished run: its final parameters."""

    status = "ok"

    def __init__(self, parameters: pd.DataFrame) -> None:
        policy = parameters[parameters["component"] == "policy"]
        model = parameters[parameters["component"] == "model"]
        self.policy_params = parameter_tree(policy)
        self.model_params = parameter_tree(model) if len(model) else None


@dataclass(frozen=True)
class StoredRun:
    """A finished run rebuilt from the store: its options, true system, task and final
    parameters (``result``, what ``certificate_table`` and ``design_model`` read)."""

    options: Any
    system: Any
    task: Any
    backend: Any
    result: StoredResult

    def closed_loop(self, backend: Any) -> tuple[Any, Any, Any, Any]:
        """(controller, numpy parameters, plant, design model) bound on ``backend``."""
        from phbench.core import PortHamiltonian

        plant = PortHamiltonian(self.system, backend)
        design = self.options.design_model(self.system, self.result, backend) or plant
        return self.options.make_controller(), self.result.policy_params, plant, design


def stored_run(store: RunFolders, run_id: str) -> StoredRun:
    """Rebuild a finished run of the ``policy`` or ``colearn`` kind (see the module)."""
    folder = store.run_folder(run_id)
    row = pd.read_parquet(folder / "runs.parquet").iloc[0]
    parameters_path = folder / "parameters.parquet"
    if not parameters_path.exists():
        raise PhbenchError(f"run {run_id}: no stored controller parameters to certify")
    spec = spec_of(row)
    kind = get_kind(spec["experiment"]["kind"])
    options = kind.parse_options(spec)
    if not hasattr(options, "certificate_table"):
        raise PhbenchError(f"run {run_id}: experiment kind {kind.name!r} has no controller")
    result = StoredResult(pd.read_parquet(parameters_path))
    if getattr(options, "paradigm", "") == "learned" and result.model_params is None:
        raise PhbenchError(f"run {run_id}: its learned model was not stored (rerun the sweep)")
    system, task, backend = resolve(spec)
    return StoredRun(options, system, task, backend, result)


def run_certificate(run: StoredRun, states: int | None = None) -> pd.DataFrame:
    """The certificate of a stored run (see the module); ``states``: the most sublevel
    states (None: the run's own settings)."""
    if states is None:
        return run.options.certificate_table(run.system, run.task, run.result)
    return _certificate_with_states(run, states)


def _certificate_with_states(run: StoredRun, states: int) -> pd.DataFrame:
    """The run's certificate as ``certificate_table`` computes it (reference backend, float64,
    its design model), its domain settings with ``states`` sublevel states."""
    from phbench.certify import certify
    from phbench.registry import default_registry

    settings = run.options.certificate_settings()
    settings = replace(settings, domain=replace(settings.domain, states=states))
    controller, params, plant, design = run.closed_loop(default_registry().reference_backend())
    return certify(controller, params, plant, design, run.task, settings)


def run_robust_episodes(run: StoredRun, plants: int) -> pd.DataFrame:
    """The ``robust_episodes`` table of a stored run's policy over ``plants`` drawn plants
    (see the module)."""
    from phbench.policy.evaluation import evaluate_on_sampled_plants

    controller, params, plant, design = run.closed_loop(run.backend)
    return evaluate_on_sampled_plants(
        controller,
        params,
        plant,
        run.task,
        model=design,
        count=plants,
        horizon=run.options.eval_horizon,
        dt=run.options.eval_dt,
    )
