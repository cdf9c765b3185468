"""One run, isolated: a RunSpec in, its ``runs`` row and the kind's tables out.

Runs wherever the executor puts it (this process, a pool worker, a Dask worker) and
returns the tables to the caller, which stores them. Before the experiment runs, the
shapes of the run's system's functions are probed on the reference backend
(``probe_system``). Whatever the experiment raises becomes a ``failed`` row with the
message (``failure_message``); the tables of a failed run are dropped. Given the sweep
that stores it (its runs folder, ``phbench.sweep.locks.Sweep``), a run is first claimed:
a run that another live sweep holds, or that has finished meanwhile, comes back as
``elsewhere`` without being computed. A worker that does not see the results folder (a
Dask worker on a machine that does not share it) computes the run unclaimed.
"""

from __future__ import annotations

import json
import time
import traceback
from typing import Any

import pandas as pd

from phbench.dotted import flatten
from phbench.experiments.base import ExperimentResult, get_kind
from phbench.progress import running, swept_text
from phbench.registry import REFERENCE_BACKEND, default_registry
from phbench.shapes import ShapeError, check_system
from phbench.sweep.locks import Sweep, heartbeat, release, try_claim
from phbench.sweep.provenance import now, process_provenance
from phbench.sweep.spec import RunOutcome, RunSpec
from phbench.sweep.store import Store
from phbench.system import System

RUNS = "runs"
STATUSES = ("ok", "failed", "diverged")
ELSEWHERE = "elsewhere"  # claimed by another sweep, or finished by one meanwhile


def spec_columns(spec: dict[str, Any]) -> dict[str, Any]:
    """The spec as flat columns (``system.parameters.mass``, ``seed``); lists as JSON."""
    return {
        key: json.dumps(value) if isinstance(value, list | dict) else value
        for key, value in flatten(spec).items()
    }


def runs_row(
    run: RunSpec, status: str, message: str, metrics: dict[str, float], started: str, wall: float
) -> pd.DataFrame:
    """The one-row ``runs`` table of a run."""
    row: dict[str, Any] = {"run_id": run.run_id, **spec_columns(run.spec)}
    row |= {"status": status, "error": message, "wall_time_s": wall, "started_at": started}
    row |= {f"metric.{name}": float(value) for name, value in metrics.items()}
    row |= process_provenance()
    row["provenance.versions"] = json.dumps(run.versions, sort_keys=True)
    return pd.DataFrame([row])


def _checked(result: Any) -> ExperimentResult:
    if not isinstance(result, ExperimentResult):
        raise TypeError(f"experiment returned {type(result).__name__}, not ExperimentResult")
    if result.status not in ("ok", "diverged"):
        raise ValueError(f"experiment returned status {result.status!r}, not ok or diverged")
    if RUNS in result.tables:
        raise ValueError(f"experiment returned a table named {RUNS!r}, which is reserved")
    return result


def failure_message(error: Exception) -> str:
    """The first line of ``Type: message``; a ``ShapeError``'s message alone, the sentence
    that names the plugin and the shapes (``phbench.shapes``)."""
    text = str(error) if isinstance(error, ShapeError) else f"{type(error).__name__}: {error}"
    return text.splitlines()[0]


def probe_system(spec: dict[str, Any]) -> None:
    """Raise ``phbench.shapes.ShapeError`` when the functions of the run's system (at the
    run's parameters) disagree with its n and m, probed on the reference backend, where an
    index past n raises (JAX clamps it to the last column instead); once per system class
    in a process (``phbench.shapes.check_system``). A run whose system cannot be made, or
    a registry without the reference backend, is left to the experiment."""
    registry = default_registry()
    system = spec.get("system")
    if not isinstance(system, dict) or REFERENCE_BACKEND not in registry.names("backend"):
        return
    try:
        plant = registry.system(system["name"], **system.get("parameters", {}))
    except Exception:  # an unknown system or a bad value: the experiment reports it
        return
    if isinstance(plant, System):
        check_system(plant, registry.reference_backend())


def execute(run: RunSpec, sweep: Sweep | None = None) -> RunOutcome:
    """Run one spec, claimed first for ``sweep`` when given (see the module); never raises
    for an error of the experiment."""
    if sweep is None or not sweep.runs_folder.parent.is_dir():
        return compute(run)  # unclaimed, or on a worker that does not see the results folder
    claim = try_claim(sweep.runs_folder / run.run_id, sweep)
    if claim is not None and Store(sweep.runs_folder.parent).is_finished(run.run_id):
        release(claim)
        claim = None
    if claim is None:
        return RunOutcome(run.run_id, ELSEWHERE, "another sweep runs it", 0.0, {})
    with heartbeat(claim):
        return compute(run)


def compute(run: RunSpec) -> RunOutcome:
    """Run one spec; never raises for an error of the experiment.

    The provenance is taken before the run (once per process), so it names the code that
    the run started with, not whatever the source tree holds when it ends."""
    process_provenance()
    started, clock = now(), time.perf_counter()
    try:
        kind = get_kind(run.spec["experiment"]["kind"], run.module)
        with running(f"run {run.run_id} {swept_text(run)}"):
            probe_system(run.spec)
            result = _checked(kind.run(run.spec))
        status, message, metrics = result.status, result.message, result.metrics
        tables = {
            name: table.assign(run_id=run.run_id)[
                ["run_id", *(column for column in table.columns if column != "run_id")]
            ]
            for name, table in result.tables.items()
        }
    except Exception as error:  # failure isolation: any error becomes a failed row
        status, metrics, tables = "failed", {}, {}
        message = failure_message(error)
        tables["errors"] = pd.DataFrame(
            {"run_id": [run.run_id], "traceback": [traceback.format_exc()]}
        )
    wall = time.perf_counter() - clock
    tables[RUNS] = runs_row(run, status, message, metrics, started, wall)
    return RunOutcome(run.run_id, status, message, wall, tables)
