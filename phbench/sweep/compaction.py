"""The compacted copy of a store: each table over many finished runs in one Parquet file.

Read run by run, a store parses one Parquet file per run and table; at tens of
milliseconds a file, 10,000 runs take minutes (``benchmarks/store_scale.py``). The
compacted copy holds the same rows in one file per table::

    <out>/compacted/index.json                 written last: the generation; per run the
                                               digest of its completion marker and the
                                               size and mtime of its own table files; the
                                               size and SHA-256 of each compacted file
    <out>/compacted/<generation>/<table>.parquet   every compacted run's rows, by run_id

``compact`` writes a new generation folder, then the index that names it (atomically),
then removes the older generations, so a kill at any moment leaves the last whole copy.
``phbench sweep`` compacts at its end when it stored runs.

A run's rows are read from the copy only while the run's completion marker is the one that
was compacted (same digest) and its own files are sound: a run rerun, added, forgotten or
damaged since is read from its own folder, left out, or skipped as damaged, so the copy
never hides a change. A compacted run's own files were checked against its marker when it
was compacted; while each still has the size and modification time recorded then, it is
not hashed again (``unchanged``), and any other file is checked in full
(``integrity.damage``), as git trusts its index's stat data. A copy whose files do not
match its index is ignored with a one-line warning, and the runs are read one by one.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import uuid
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from phbench.errors import PhbenchError
from phbench.sweep.files import read_json, write_atomically, write_json
from phbench.sweep.integrity import file_records, table_path

FOLDER = "compacted"
INDEX = "index.json"


def marker_digest(marker: Mapping[str, Any]) -> str:
    """A short SHA-256 of a completion marker's content (its keys sorted)."""
    text = json.dumps(marker, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def file_stats(folder: Path, names: Iterable[str]) -> dict[str, list[int]]:
    """Table name -> [size in bytes, modification time in ns] of a run's table files."""
    stats = {}
    for name in names:
        info = table_path(folder, name).stat()
        stats[name] = [info.st_size, info.st_mtime_ns]
    return stats


def run_entry(folder: Path, marker: Mapping[str, Any]) -> dict[str, Any]:
    """The index entry of a sound run in ``folder``: its marker's digest, its files' stats."""
    return {"marker": marker_digest(marker), "files": file_stats(folder, marker["tables"])}


@dataclass(frozen=True)
class CompactedCopy:
    """The compacted copy of a store at ``root`` (``root/compacted``), as its index says.

    Attributes:
        folder: the generation folder holding the table files.
        runs: run_id -> its entry (``run_entry``) when it was compacted.
        files: table name -> {"size": bytes, "sha256": hex} of its compacted file.
    """

    folder: Path
    runs: dict[str, dict[str, Any]]
    files: dict[str, dict[str, Any]]

    def current_runs(self, markers: Mapping[str, Any]) -> set[str]:
        """The compacted runs whose marker in ``markers`` is still the one compacted."""
        return {
            run_id
            for run_id, entry in self.runs.items()
            if isinstance(markers.get(run_id), dict)
            and marker_digest(markers[run_id]) == entry.get("marker")
        }

    def unchanged(self, run_id: str, folder: Path) -> bool:
        """Whether every table file of a current compacted run has the size and mtime it
        had when it was compacted (so is still the file that was checked then)."""
        recorded = self.runs[run_id].get("files", {})
        try:
            return file_stats(folder, recorded) == recorded
        except OSError:
            return False

    def table(self, name: str, run_ids: set[str]) -> pd.DataFrame | None:
        """The rows of table ``name`` of the runs ``run_ids`` (None: no such table); a
        ``PhbenchError`` when the file does not match the index."""
        if name not in self.files:
            return None
        path = table_path(self.folder, name)
        records = file_records(self.folder, [name])
        expected = self.files[name]
        if (records["files"][name], records["sha256"][name]) != (
            expected.get("size"),
            expected.get("sha256"),
        ):
            raise PhbenchError(f"{path}: size or checksum differs from {INDEX}")
        frame = pd.read_parquet(path)
        return frame[frame["run_id"].isin(run_ids)].reset_index(drop=True)


def read_copy(root: Path) -> CompactedCopy | None:
    """The compacted copy of the store at ``root``, or None when there is none (or its
    index cannot be read: warned about, the store is then read run by run)."""
    path = root / FOLDER / INDEX
    if not path.is_file():
        return None
    try:
        index = read_json(path)
        runs, files = dict(index["runs"]), dict(index["files"])
        if not all(isinstance(entry, dict) for entry in (*runs.values(), *files.values())):
            raise ValueError("entries are not objects")
        return CompactedCopy(root / FOLDER / str(index["generation"]), runs, files)
    except (PhbenchError, KeyError, TypeError, ValueError):
        warnings.warn(f"{path}: not a compacted-copy index, ignored", stacklevel=3)
        return None


def write_copy(
    root: Path,
    tables: Iterable[tuple[str, pd.DataFrame]],
    runs: Callable[[], Mapping[str, Any]],
) -> int:
    """Write a new generation of the compacted copy: ``tables`` (name, rows), then the
    index of the runs ``runs()`` (run_id -> ``run_entry``, asked once the tables are
    written; rows of other runs in the files are never read), then remove the older
    generations. Returns how many runs the index holds."""
    base = root / FOLDER
    generation = uuid.uuid4().hex[:12]
    folder = base / generation
    folder.mkdir(parents=True, exist_ok=True)
    names = []
    for name, table in tables:
        write_atomically(
            table_path(folder, name), lambda path, t=table: t.to_parquet(path, index=False)
        )
        names.append(name)
    records = file_records(folder, names)
    index = {
        "generation": generation,
        "runs": dict(sorted(runs().items())),
        "files": {
            name: {"size": records["files"][name], "sha256": records["sha256"][name]}
            for name in names
        },
    }
    write_json(base / INDEX, index)
    for old in base.iterdir():
        if old.is_dir() and old.name != generation:
            shutil.rmtree(old, ignore_errors=True)
    return len(index["runs"])
