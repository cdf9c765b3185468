"""The results folder of a sweep: one folder per run, atomic Parquet, a marker written last.

Layout::

    <out>/sweep.json                    the config, swept keys and run ids of the last sweep
    <out>/runs/<run_id>/<table>.parquet one file per table (``runs`` always)
    <out>/runs/<run_id>/complete.json   written last: the run is finished

Every file is written to a temporary name in the same folder and moved into place with
``os.replace``, so a killed sweep leaves whole files or none. A run folder without its
marker is unfinished: it is cleared and run again. Only Parquet and JSON are read back.

The marker records each table file's size in bytes (``files``). A finished run whose
table file is missing, has another size or cannot be read as Parquet is *damaged*: loading
skips it with a one-line warning naming the run and the file, and ``finished`` leaves it
out, so the next ``phbench sweep`` runs it again. (Markers written before sizes were
recorded are checked for the files' presence and readability only.)
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from phbench.errors import PhbenchError
from phbench.sweep.claims import CLAIM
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
        return json.loads(path.read_text(encoding="utf-8"))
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
        """run_id -> status of every finished run that is not damaged."""
        return {
            run_id: marker["status"]
            for run_id, marker in self.markers().items()
            if self.damage(run_id, marker) is None
        }

    def is_finished(self, run_id: str) -> bool:
        """Whether one run is finished and not damaged (reads only its own marker)."""
        path = self.run_folder(run_id) / MARKER
        if not path.is_file():
            return False
        try:
            marker = read_json(path)
        except PhbenchError:
            return False
        return self.damage(run_id, marker) is None

    def damage(self, run_id: str, marker: dict[str, Any]) -> str | None:
        """Why a finished run is damaged (a missing file or one of another size), or None."""
        folder = self.run_folder(run_id)
        sizes = marker.get("files", {})
        for name in marker.get("tables", []):
            path = folder / f"{name}.parquet"
            if not path.is_file():
                return f"{path}: missing"
            if name in sizes and path.stat().st_size != sizes[name]:
                return f"{path}: {path.stat().st_size} bytes, {sizes[name]} written"
        return None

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
        folder.mkdir(parents=True, exist_ok=True)
        for leftover in folder.iterdir():  # of an interrupted attempt; the claim stays
            if leftover.name == CLAIM:
                continue
            shutil.rmtree(leftover) if leftover.is_dir() else leftover.unlink()
        for name, table in outcome.tables.items():
            write_atomically(
                folder / f"{name}.parquet", lambda path, t=table: t.to_parquet(path, index=False)
            )
        marker = {
            "run_id": outcome.run_id,
            "status": outcome.status,
            "tables": sorted(outcome.tables),
            "files": {name: (folder / f"{name}.parquet").stat().st_size for name in outcome.tables},
        }
        write_json(folder / MARKER, marker)
        (folder / CLAIM).unlink(missing_ok=True)  # the run is stored: its claim has ended

    def add_table(self, run_id: str, name: str, table: pd.DataFrame) -> None:
        """Add (or replace) one table of a finished run, then rewrite its marker."""
        folder = self.run_folder(run_id)
        marker = read_json(folder / MARKER)
        write_atomically(
            folder / f"{name}.parquet", lambda path: table.to_parquet(path, index=False)
        )
        marker["tables"] = sorted({*marker["tables"], name})
        if "files" in marker:
            marker["files"][name] = (folder / f"{name}.parquet").stat().st_size
        write_json(folder / MARKER, marker)

    def load(self) -> dict[str, pd.DataFrame]:
        """Every table, concatenated over the finished runs that are not damaged (in run_id
        order); each damaged run is skipped with a warning naming it and the file."""
        parts: dict[str, list[pd.DataFrame]] = {}
        damaged = 0
        for run_id, marker in self.markers().items():
            frames, reason = self._read_run(run_id, marker)
            if reason is not None:
                damaged += 1
                warnings.warn(
                    f"damaged run {run_id} skipped ({reason}); `phbench sweep` runs it again",
                    stacklevel=2,
                )
                continue
            for name, frame in frames.items():
                parts.setdefault(name, []).append(frame)
        return {name: pd.concat(frames, ignore_index=True) for name, frames in parts.items()}

    def _read_run(
        self, run_id: str, marker: dict[str, Any]
    ) -> tuple[dict[str, pd.DataFrame], str | None]:
        """(tables, None) of a finished run, or ({}, why it is damaged)."""
        reason = self.damage(run_id, marker)
        if reason is not None:
            return {}, reason
        frames = {}
        for name in marker["tables"]:
            path = self.run_folder(run_id) / f"{name}.parquet"
            try:
                frames[name] = pd.read_parquet(path)
            except (OSError, ValueError) as error:
                return {}, f"{path}: not readable as Parquet ({type(error).__name__})"
        return frames, None
