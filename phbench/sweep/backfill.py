"""Tables added to the finished runs of a results folder after their sweep.

``phbench certify`` adds a run's ``certificates`` table (``certify_folder``) and ``phbench
robust`` its ``robust_episodes`` (``score_folder``): each computed from the run rebuilt
from the store (``phbench.experiments.stored_runs``) and written into the run's folder
(``Store.add_table``). ``for_each_run`` goes over every finished run, reusing a stored
table unless forced, and reports a line per run as it goes (``progress``).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from phbench.errors import PhbenchError
from phbench.experiments.stored_runs import run_certificate, run_robust_episodes, stored_run
from phbench.sweep.store import Store

CERTIFICATES = "certificates"
ROBUST_EPISODES = "robust_episodes"
RunTable = Callable[[Store, str], pd.DataFrame]
Progress = Callable[[str], None]
Describe = Callable[[pd.DataFrame], str]


def _added(store: Store, run_id: str, name: str, table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with the run's id as its first column, stored as the run's table ``name``."""
    table = table.assign(run_id=run_id)[["run_id", *table.columns]]
    store.add_table(run_id, name, table)
    return table


def certify_run(store: Store, run_id: str, states: int | None = None) -> pd.DataFrame:
    """Compute and store the certificate of one finished ``ok`` run; returns the table.
    ``states``: the most sublevel states (None: the run's own settings)."""
    table = run_certificate(stored_run(store, run_id), states)
    return _added(store, run_id, CERTIFICATES, table)


def score_run(store: Store, run_id: str, plants: int) -> pd.DataFrame:
    """Score one finished run's policy over ``plants`` drawn plants and store the table."""
    table = run_robust_episodes(stored_run(store, run_id), plants)
    return _added(store, run_id, ROBUST_EPISODES, table)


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
    return for_each_run(folder, CERTIFICATES, compute, force, progress, sample_sizes)


def score_folder(folder: Path, plants: int, force: bool = False) -> dict[str, pd.DataFrame | str]:
    """``robust_episodes`` of every finished run under ``folder`` (a sweep folder or one
    run's folder): run_id -> its table, or why it has none. Stored tables are kept unless
    ``force``."""
    compute = functools.partial(score_run, plants=plants)
    return for_each_run(folder, ROBUST_EPISODES, compute, force)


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
