"""Run a sweep: expand, skip what is finished, execute the rest, store as runs finish."""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, TextIO

from phbench import __version__
from phbench.progress import SweepProgress
from phbench.sweep.config import DEFAULT_RESULTS, SweepConfig
from phbench.sweep.executors import Executor
from phbench.sweep.expand import expand
from phbench.sweep.files import WriteError
from phbench.sweep.locks import clear_stale, this_sweep
from phbench.sweep.reuse import reuse_runs
from phbench.sweep.spec import RunSpec
from phbench.sweep.store import Store
from phbench.sweep.worker import ELSEWHERE

Rerun = Literal["none", "failed", "all"]


@dataclass
class SweepReport:
    """What a sweep did: its folder, how many runs ended how (``cached``: before), and why
    it stopped before its end (a run whose tables could not be written), or None."""

    folder: Path
    total: int
    cached: int
    counts: dict[str, int]
    stopped: str | None = None


def swept_columns(runs: list[RunSpec]) -> list[str]:
    """The columns of ``runs`` that the axes vary, in axis order."""
    return list(dict.fromkeys(key for run in runs for key in run.swept))


def manifest(config: SweepConfig, runs: list[RunSpec]) -> dict[str, object]:
    """What ``sweep.json`` records: the config, the swept columns and the run ids."""
    return {
        "name": config.name,
        "phbench": __version__,
        "config": config.model_dump(mode="json"),
        "swept": swept_columns(runs),
        "run_ids": [run.run_id for run in runs],
    }


def run_sweep(
    config: SweepConfig,
    source: str,
    executor: Executor,
    results: Path = DEFAULT_RESULTS,
    rerun: Rerun = "none",
    stream: TextIO | None = None,
    reuse: Sequence[Path] = (),
) -> SweepReport:
    """Run every unfinished run of the sweep; ``rerun="failed"`` runs failed ones again,
    ``rerun="all"`` every run (their stored tables are replaced, never duplicated).

    A run whose tables cannot be written is lost (left unfinished) and stops the sweep: the
    runs not started are not started, those in flight are not stored (the executor's
    exit), the finished ones stay. A full disk or a failing one would fail every next
    write, each after its run was computed for nothing. When runs were stored, the store
    is compacted at the end (``Store.compact``; a failure to do so is a warning: the runs
    stay readable one by one). Runs that the folder lacks are first copied from sound
    finished copies under the ``reuse`` roots (``phbench.sweep.reuse``)."""
    runs = expand(config, source)
    store = Store(config.output_folder(source, results))
    store.write_manifest(manifest(config, runs))
    reused = reuse_runs(store, [run.run_id for run in runs], reuse)
    if reused:
        copied = f"{len(reused)} runs copied from {', '.join(map(str, reuse))}"
        print(copied, file=stream or sys.stderr)
    finished = store.finished()
    for run in runs:
        status = finished.get(run.run_id)
        if status is not None and (rerun == "all" or (rerun == "failed" and status == "failed")):
            store.forget(run.run_id)
            del finished[run.run_id]
    todo = [run for run in runs if run.run_id not in finished]
    clear_stale(store.runs)  # claims that a killed sweep of this host left on any worker
    progress = SweepProgress(len(runs), len(runs) - len(todo), stream)
    stopped = None
    stored = 0
    with executor:
        progress.start(executor.description)
        for run, outcome in executor.run(todo, this_sweep(store.runs.resolve())):
            if isinstance(outcome, BaseException):
                message = f"{type(outcome).__name__}: {outcome}".splitlines()[0]
                progress.finished(run, "lost", 0.0, f"{message} (rerun the sweep to retry)")
                continue
            if outcome.status == ELSEWHERE:
                progress.finished(run, ELSEWHERE, 0.0, outcome.message)
                continue
            try:
                store.write(outcome)
            except WriteError as error:
                stopped = str(error)
                progress.finished(run, "lost", outcome.wall_time_s, f"{stopped}; sweep stopped")
                break
            progress.finished(run, outcome.status, outcome.wall_time_s, outcome.message)
            stored += 1
    progress.close()
    if stored:
        compact(store)
    counts = dict(progress.counts)
    return SweepReport(store.root, progress.total, progress.cached, counts, stopped)


def compact(store: Store) -> None:
    """``store.compact()``, or a one-line warning when its files cannot be written."""
    try:
        store.compact()
    except (WriteError, OSError) as error:
        warnings.warn(
            f"{store.root}: not compacted ({error}); runs are read one by one", stacklevel=2
        )
