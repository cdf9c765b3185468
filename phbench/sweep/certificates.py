"""Certificates of finished sweep runs, rebuilt from the store (``phbench certify``).

A run's spec is its ``runs`` row (the flat columns of ``phbench.sweep.worker.spec_columns``,
JSON for lists); its controller parameters, and a learned model's, are the ``parameters``
table (``phbench.sweep.figure_data``). The certificate is computed by the run's experiment
kind (``certificate_table`` of ``policy`` and ``colearn``) exactly as at the end of a run and
written into the run's folder as the ``certificates`` table; with ``states``, on the run's own
certificate settings (``certificate_settings``) with that many sublevel states
(``phbench.certify.DomainSettings.states``) instead. ``for_each_run`` reports a line per run
as it goes (``progress``).
"""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from phbench.errors import PhbenchError
from phbench.sweep.dotted import set_dotted
from phbench.sweep.experiments import get_kind
from phbench.sweep.figure_data import parameter_tree
from phbench.sweep.store import Store

TABLE = "certificates"
SPEC_PREFIXES = ("system.", "task", "backend.", "experiment.", "seed")
RunTable = Callable[[Store, str], pd.DataFrame]
Progress = Callable[[str], None]
Describe = Callable[[pd.DataFrame], str]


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


def stored_run(store: Store, run_id: str) -> StoredRun:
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
    from phbench.sweep.policy_kind import resolve

    system, task, backend = resolve(spec)
    return StoredRun(options, system, task, backend, result)


def certify_run(store: Store, run_id: str, states: int | None = None) -> pd.DataFrame:
    """Compute and store the certificate of one finished ``ok`` run; returns the table.
    ``states``: the most sublevel states (None: the run's own settings)."""
    run = stored_run(store, run_id)
    if states is None:
        table = run.options.certificate_table(run.system, run.task, run.result)
    else:
        table = _certificate_with_states(run, states)
    table = table.assign(run_id=run_id)[["run_id", *table.columns]]
    store.add_table(run_id, TABLE, table)
    return table


def _certificate_with_states(run: StoredRun, states: int) -> pd.DataFrame:
    """The run's certificate as ``certificate_table`` computes it (reference backend, float64,
    its design model), its domain settings with ``states`` sublevel states."""
    from phbench.certify import certify
    from phbench.registry import default_registry

    settings = run.options.certificate_settings()
    settings = replace(settings, domain=replace(settings.domain, states=states))
    controller, params, plant, design = run.closed_loop(default_registry().reference_backend())
    return certify(controller, params, plant, design, run.task, settings)


def certify_folder(
    folder: Path,
    force: bool = False,
    states: int | None = None,
    progress: Progress | None = None,
) -> dict[str, pd.DataFrame | str]:
    """Certificates of every finished run under ``folder`` (a sweep folder or one run's
    folder): run_id -> its table, or the reason it has none. Stored tables are reused
    unless ``force``; ``states`` as in ``certify_run``; ``progress`` gets a line per run
    (``for_each_run``), with the sample sizes of its table."""
    from phbench.certify.summary import sample_sizes

    compute = functools.partial(certify_run, states=states)
    return for_each_run(folder, TABLE, compute, force, progress, sample_sizes)


def for_each_run(
    folder: Path,
    table: str,
    compute: RunTable,
    force: bool = False,
    progress: Progress | None = None,
    describe: Describe | None = None,
) -> dict[str, pd.DataFrame | str]:
    """``table`` of every finished run under ``folder`` (a sweep folder or one run's
    folder): run_id -> the stored table, or ``compute(store, run_id)`` (which stores it)
    when the run has none or ``force``, or the reason it has none (not ``ok``, or what
    ``compute`` raised). ``progress`` gets "[i/N] run ID: ..." lines as it goes: before a
    computation and after each run (stored, computed in s, or skipped), with
    ``describe(table)`` appended."""
    folder = Path(folder)
    one_run = (folder / "runs.parquet").exists() and folder.parent.name == "runs"
    store = Store(folder.parent.parent if one_run else folder)
    if not store.root.is_dir():
        raise PhbenchError(f"{folder}: no such results folder")
    finished = store.finished()  # verifies every run's files once
    run_ids = [folder.name] if one_run else sorted(finished)
    if not run_ids:
        raise PhbenchError(f"{folder}: no finished runs")
    out: dict[str, pd.DataFrame | str] = {}
    for index, run_id in enumerate(run_ids, start=1):
        say = _progress_line(progress, f"[{index}/{len(run_ids)}] run {run_id}: ")
        path = store.run_folder(run_id) / f"{table}.parquet"
        stored, start = path.exists() and not force, time.perf_counter()
        if finished.get(run_id) != "ok":
            out[run_id] = f"status {finished.get(run_id)}"
        elif stored:
            out[run_id] = pd.read_parquet(path)
        else:
            say(f"computing the {table} table")
            try:
                out[run_id] = compute(store, run_id)
            except PhbenchError as error:
                out[run_id] = str(error)
        say(_outcome(out[run_id], stored, start, describe))
    return out


def _progress_line(progress: Progress | None, prefix: str) -> Progress:
    """A function that passes ``prefix + text`` to ``progress`` (nothing when None)."""
    return (lambda text: None) if progress is None else (lambda text: progress(prefix + text))


def _outcome(
    outcome: pd.DataFrame | str, stored: bool, start: float, describe: Describe | None
) -> str:
    """One run's progress after the fact: skipped (why), stored or computed in s, and
    ``describe`` of its table."""
    if isinstance(outcome, str):
        return f"skipped ({outcome})"
    done = "stored" if stored else f"computed in {time.perf_counter() - start:.1f} s"
    return done if describe is None else f"{done}: {describe(outcome)}"
