"""The results folder of a sweep: one folder per run, atomic Parquet, a marker written last.

Layout::

    <out>/sweep.json                    the config, swept keys and run ids of the last sweep
    <out>/runs/<run_id>/<table>.parquet one file per table (``runs`` always)
    <out>/runs/<run_id>/complete.json   written last: the run is finished

Every file is written to a temporary name in the same folder and moved into place with
``os.replace``, so a killed sweep leaves whole files or none. A run folder without its
marker is unfinished: it is cleared and run again. Only Parquet and JSON are read back.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from phbench.errors import PhbenchError
from phbench.sweep.worker import RunOutcome

MARKER = "complete.json"
MANIFEST = "sweep.json"
RUNS_FOLDER = "runs"


def write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(temporary)`` on a temporary file beside ``path``, then move it there."""
    descriptor, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(descriptor)
    temporary = Path(name)
    try:
        write(temporary)
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def write_json(path: Path, value: Any) -> None:
    write_atomically(path, lambda temporary: temporary.write_text(json.dumps(value, indent=1)))


def read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise PhbenchError(f"{path}: cannot read ({error})") from None


class Store:
    """The results folder ``root`` of one sweep."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.runs = root / RUNS_FOLDER

    def run_folder(self, run_id: str) -> Path:
        return self.runs / run_id

    def markers(self) -> dict[str, dict[str, Any]]:
        """run_id -> completion marker (status, tables) of every finished run."""
        if not self.runs.is_dir():
            return {}
        return {path.parent.name: read_json(path) for path in sorted(self.runs.glob(f"*/{MARKER}"))}

    def finished(self) -> dict[str, str]:
        """run_id -> status of every finished run."""
        return {run_id: marker["status"] for run_id, marker in self.markers().items()}

    def forget(self, run_id: str) -> None:
        """Drop a run (finished or not), so that it runs again."""
        shutil.rmtree(self.run_folder(run_id), ignore_errors=True)

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        write_json(self.root / MANIFEST, manifest)

    def manifest(self) -> dict[str, Any] | None:
        path = self.root / MANIFEST
        return read_json(path) if path.exists() else None

    def write(self, outcome: RunOutcome) -> None:
        """Store a finished run: its tables, then its marker."""
        folder = self.run_folder(outcome.run_id)
        if folder.exists():
            shutil.rmtree(folder)  # leftovers of an interrupted attempt
        folder.mkdir(parents=True)
        for name, table in outcome.tables.items():
            write_atomically(
                folder / f"{name}.parquet", lambda path, t=table: t.to_parquet(path, index=False)
            )
        marker = {
            "run_id": outcome.run_id,
            "status": outcome.status,
            "tables": sorted(outcome.tables),
        }
        write_json(folder / MARKER, marker)

    def add_table(self, run_id: str, name: str, table: pd.DataFrame) -> None:
        """Add (or replace) one table of a finished run, then rewrite its marker."""
        folder = self.run_folder(run_id)
        marker = read_json(folder / MARKER)
        write_atomically(
            folder / f"{name}.parquet", lambda path: table.to_parquet(path, index=False)
        )
        marker["tables"] = sorted({*marker["tables"], name})
        write_json(folder / MARKER, marker)

    def tables(self) -> dict[str, list[Path]]:
        """Table name -> its Parquet files, over the finished runs."""
        files: dict[str, list[Path]] = {}
        for run_id, marker in self.markers().items():
            for name in marker["tables"]:
                files.setdefault(name, []).append(self.run_folder(run_id) / f"{name}.parquet")
        return files

    def load(self) -> dict[str, pd.DataFrame]:
        """Every table, concatenated over the finished runs (in run_id order)."""
        return {
            name: pd.concat([pd.read_parquet(path) for path in paths], ignore_index=True)
            for name, paths in self.tables().items()
        }
