"""Read a sweep's results: tables as pandas DataFrames, a summary, CSV export.

``load(folder)`` concatenates each table over the finished runs of the folder; every
table has a ``run_id`` column, and ``runs`` holds one row per run (spec, status, metrics,
provenance). Only Parquet and JSON are read.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from phbench.errors import PhbenchError
from phbench.sweep.store import Store

SUMMARY_ROWS = 40


def _store(folder: Path) -> Store:
    store = Store(Path(folder))
    if not store.root.is_dir():
        raise PhbenchError(f"{folder}: no such results folder")
    return store


def display_path(folder: Path) -> Path:
    """``folder`` as a user reads it: relative to the working directory when inside it."""
    try:
        return folder.resolve().relative_to(Path.cwd().resolve())
    except ValueError:
        return folder


def load(folder: Path | str) -> dict[str, pd.DataFrame]:
    """Table name -> DataFrame over the finished runs of the sweep in ``folder``."""
    return _store(Path(folder)).load()


def export_csv(folder: Path | str, destination: Path | str) -> list[Path]:
    """Write every table of ``folder`` as ``<destination>/<table>.csv``; return the paths."""
    target = Path(destination)
    target.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, table in sorted(load(folder).items()):
        path = target / f"{name}.csv"
        table.to_csv(path, index=False)
        paths.append(path)
    return paths


def summary(folder: Path | str, max_rows: int = SUMMARY_ROWS) -> str:
    """A table of the runs (swept values, status, metrics, wall time) and the totals."""
    store = _store(Path(folder))
    manifest = store.manifest() or {}
    loaded = store.read(["runs"])
    runs = loaded.tables.get("runs")
    expected = len(manifest.get("run_ids", []))
    damaged = f", {len(loaded.damaged)} damaged (skipped)" if loaded.damaged else ""
    if runs is None or runs.empty:
        return (
            f"{display_path(store.root)}: no finished runs"
            + (f" of {expected}" if expected else "")
            + damaged
        )
    swept = [column for column in manifest.get("swept", []) if column in runs.columns]
    metrics = [column for column in runs.columns if column.startswith("metric.")]
    shown = runs[["run_id", *swept, "status", *metrics, "wall_time_s"]].rename(
        columns=lambda column: column.removeprefix("metric.")
    )
    if manifest.get("run_ids"):
        order = {run_id: i for i, run_id in enumerate(manifest["run_ids"])}
        shown = shown.sort_values("run_id", key=lambda ids: ids.map(order), na_position="last")
    text = shown.head(max_rows).to_string(index=False, float_format=lambda x: f"{x:.4g}")
    if len(shown) > max_rows:
        text += f"\n... {len(shown) - max_rows} more runs"
    counts = runs["status"].value_counts()
    totals = ", ".join(
        f"{status} {counts.get(status, 0)}" for status in ("ok", "failed", "diverged")
    )
    pending = len(set(manifest.get("run_ids", [])) - set(runs["run_id"]) - set(loaded.damaged))
    tail = f", {pending} not finished" if pending else ""
    again = "; rerun the sweep to resume" if pending or damaged else ""
    return f"{text}\n{len(runs)} runs in {display_path(store.root)}: {totals}{damaged}{tail}{again}"
