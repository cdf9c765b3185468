"""The results folder of a sweep: one folder per run, atomic Parquet, a marker written last.

Layout::

    <out>/sweep.json                    the config, swept keys and run ids of the last sweep
    <out>/runs/<run_id>/<table>.parquet one file per table (``runs`` always)
    <out>/runs/<run_id>/complete.json   written last: the run is finished

Every file is written to a temporary name in the same folder and moved into place with
``os.replace`` (``phbench.sweep.files``), so a killed sweep leaves whole files or none. A
run folder without its marker is unfinished: it is cleared and run again. A run whose
files cannot be written (a full disk, an I/O error, no permission) is dropped, claim and
all, and the ``WriteError`` names the path and the errno: the run stays unfinished. Only
Parquet and JSON are read back.

The marker records each table file's size in bytes and the SHA-256 of its bytes
(``phbench.sweep.integrity``). A finished run whose marker is unreadable, or whose table
file is missing, unreadable, of another size or checksum, or not Parquet, is *damaged*:
loading skips it with a one-line warning naming the run and the file (and a count), and
``finished`` leaves it out, so the next ``phbench sweep`` runs it again. Each file is
verified once per load. (Markers written before checksums were recorded are checked by
size, those before sizes by presence; a run's Parquet is parsed only by ``load``.)

``<out>/compacted/`` holds the compacted copy (``phbench.sweep.compaction``): each table
over the runs finished when it was written, one file per table, so a store of thousands
of runs loads in seconds. ``phbench sweep`` writes it at its end; reads take a run from it
only while the run is the one compacted, and a compacted run whose files have kept their
size and modification time is not hashed again.
"""

from __future__ import annotations

import shutil
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from phbench.errors import PhbenchError
from phbench.sweep.compaction import CompactedCopy, read_copy, run_entry, write_copy
from phbench.sweep.files import WriteError, read_json, write_atomically, write_json, writing
from phbench.sweep.integrity import Damage, damage, file_records, table_path
from phbench.sweep.locks import CLAIM
from phbench.sweep.spec import RunOutcome

MARKER = "complete.json"
MANIFEST = "sweep.json"
RUNS_FOLDER = "runs"


@dataclass
class Loaded:
    """The tables over a store's sound finished runs, and its damaged runs."""

    tables: dict[str, pd.DataFrame]
    damaged: dict[str, Damage]


class Store:
    """The results folder ``root`` of one sweep."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.runs = root / RUNS_FOLDER

    def run_folder(self, run_id: str) -> Path:
        return self.runs / run_id

    def markers(self) -> dict[str, Any]:
        """run_id -> completion marker of every run that has one (None: unreadable)."""
        if not self.runs.is_dir():
            return {}
        paths = sorted(self.runs.glob(f"*/{MARKER}"), key=lambda path: path.parent.name)
        return {path.parent.name: _marker(path) for path in paths}

    def finished(self) -> dict[str, str]:
        """run_id -> status of every finished run that is not damaged."""
        markers = self.markers()
        sound, _, _ = self._sound(markers, read_copy(self.root))
        return {run_id: markers[run_id]["status"] for run_id in sound}

    def is_finished(self, run_id: str) -> bool:
        """Whether one run is finished and not damaged (reads only its own marker)."""
        path = self.run_folder(run_id) / MARKER
        return path.is_file() and self.damage(run_id, _marker(path)) is None

    def damage(self, run_id: str, marker: Any) -> Damage | None:
        """Why a finished run is damaged (see the module), or None; its Parquet unparsed."""
        folder = self.run_folder(run_id)
        return damage(folder, folder / MARKER, marker)

    def forget(self, run_id: str) -> None:
        """Drop a run (finished or not), so that it runs again."""
        shutil.rmtree(self.run_folder(run_id), ignore_errors=True)

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        write_json(self.root / MANIFEST, manifest)

    def manifest(self) -> dict[str, Any] | None:
        """The record of the last sweep (None: none yet); an error when it is not one."""
        path = self.root / MANIFEST
        if not path.exists():
            return None
        manifest = read_json(path)
        if not isinstance(manifest, dict) or not all(
            isinstance(manifest.get(key, []), list) for key in ("run_ids", "swept")
        ):
            raise PhbenchError(
                f"{path}: not a sweep record (an object with lists run_ids and swept); "
                "`phbench sweep` of its config writes it again"
            )
        return manifest

    def write(self, outcome: RunOutcome) -> None:
        """Store a finished run: its tables, then its marker. When a file cannot be written
        the run is dropped (see the module) and the WriteError raised."""
        try:
            self._write(outcome)
        except WriteError:
            self.forget(outcome.run_id)  # frees the space; the claim goes, the run can rerun
            raise
        (self.run_folder(outcome.run_id) / CLAIM).unlink(missing_ok=True)  # its claim ends

    def _write(self, outcome: RunOutcome) -> None:
        folder = self.run_folder(outcome.run_id)
        with writing(folder):
            folder.mkdir(parents=True, exist_ok=True)
            for leftover in folder.iterdir():  # of an interrupted attempt; the claim stays
                if leftover.name == CLAIM:
                    continue
                shutil.rmtree(leftover) if leftover.is_dir() else leftover.unlink()
        for name, table in outcome.tables.items():
            write_atomically(
                table_path(folder, name), lambda path, t=table: t.to_parquet(path, index=False)
            )
        tables = sorted(outcome.tables)
        marker = {"run_id": outcome.run_id, "status": outcome.status, "tables": tables}
        with writing(folder):  # reads the tables back for their sizes and checksums
            records = file_records(folder, tables)
        write_json(folder / MARKER, marker | records)

    def add_table(self, run_id: str, name: str, table: pd.DataFrame) -> None:
        """Add (or replace) one table of a finished run, then rewrite its marker."""
        folder = self.run_folder(run_id)
        marker = read_json(folder / MARKER)
        write_atomically(table_path(folder, name), lambda path: table.to_parquet(path, index=False))
        marker["tables"] = sorted({*marker["tables"], name})
        for key, records in file_records(folder, [name]).items():
            marker.setdefault(key, {}).update(records)
        write_json(folder / MARKER, marker)

    def read(self, names: Sequence[str] | None = None) -> Loaded:
        """Every table (or only the tables ``names``), concatenated over the sound finished
        runs (in run_id order, rows of the compacted copy where it is current:
        ``phbench.sweep.compaction``), and the damaged runs; each damaged run is warned
        about in one line naming it and the file, then their count."""
        markers = self.markers()
        copy = read_copy(self.root)
        sound, current, damaged = self._sound(markers, copy)
        tables, unreadable = self._tables(markers, sound, names, copy, current)
        damaged |= unreadable
        for run_id, reason in sorted(damaged.items()):
            warnings.warn(
                f"damaged run {run_id} skipped ({reason}); `phbench sweep` runs it again",
                stacklevel=2,
            )
        if damaged:
            warnings.warn(
                f"{len(damaged)} of {len(markers)} finished runs damaged and skipped "
                f"(`phbench store check {self.root}` lists them)",
                stacklevel=2,
            )
        return Loaded(tables, damaged)

    def compact(self) -> int:
        """Write the compacted copy of every sound finished run, one table at a time
        (``phbench.sweep.compaction``); runs found damaged are left out of it. Returns
        how many runs the copy holds."""
        markers = self.markers()
        copy = read_copy(self.root)
        sound, current, _ = self._sound(markers, copy)
        names = sorted({name for run_id in sound for name in markers[run_id]["tables"]})
        unreadable: dict[str, Damage] = {}

        def tables() -> Iterator[tuple[str, pd.DataFrame]]:
            for name in names:
                read, found = self._tables(markers, sound, [name], copy, current)
                unreadable.update(found)
                if name in read:
                    yield name, read[name]

        def compacted() -> dict[str, Any]:
            return {
                run_id: run_entry(self.run_folder(run_id), markers[run_id])
                for run_id in sound
                if run_id not in unreadable
            }

        return write_copy(self.root, tables(), compacted)

    def _sound(
        self, markers: dict[str, Any], copy: CompactedCopy | None
    ) -> tuple[list[str], set[str], dict[str, Damage]]:
        """The sound finished runs (in run_id order), those of them the compacted copy
        holds current, and the damaged runs; a current compacted run whose files are
        unchanged since is sound without hashing them."""
        current = copy.current_runs(markers) if copy is not None else set()
        sound, damaged = [], {}
        for run_id, marker in markers.items():
            if (
                run_id in current
                and copy is not None
                and copy.unchanged(run_id, self.run_folder(run_id))
            ):
                sound.append(run_id)
                continue
            reason = self.damage(run_id, marker)
            if reason is None:
                sound.append(run_id)
            else:
                damaged[run_id] = reason
        return sound, current - set(damaged), damaged

    def _tables(
        self,
        markers: dict[str, Any],
        sound: Sequence[str],
        names: Sequence[str] | None,
        copy: CompactedCopy | None,
        current: set[str],
    ) -> tuple[dict[str, pd.DataFrame], dict[str, Damage]]:
        """The tables (all, or ``names``) over the ``sound`` runs: the compacted copy's rows
        of the ``current`` ones, each other run's own files; and the runs whose Parquet
        cannot be parsed."""
        from_copy = set(current)
        parts: dict[str, list[pd.DataFrame]] = {}
        if copy is not None and from_copy:
            wanted = set(copy.files) if names is None else set(names) & set(copy.files)
            try:
                for name in sorted(wanted):
                    parts[name] = [copy.table(name, from_copy)]
            except PhbenchError as error:
                warnings.warn(
                    f"compacted copy ignored ({error}); runs read one by one", stacklevel=3
                )
                parts, from_copy = {}, set()
        unreadable = {}
        mixed: set[str] = set()
        for run_id in sound:
            if run_id in from_copy:
                continue
            frames, reason = self._parse(run_id, markers[run_id], names)
            if reason is not None:
                unreadable[run_id] = reason
                continue
            for name, frame in frames.items():
                if name in parts and from_copy:
                    mixed.add(name)
                parts.setdefault(name, []).append(frame)
        tables = {}
        for name, frames in parts.items():
            table = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
            if name in mixed:
                table = table.sort_values("run_id", kind="stable", ignore_index=True)
            tables[name] = table
        return tables, unreadable

    def load(self) -> dict[str, pd.DataFrame]:
        """Every table over the sound finished runs (``read``, which warns of damaged ones)."""
        return self.read().tables

    def verify(self, run_id: str, marker: Any) -> Damage | None:
        """Why a finished run is damaged, its Parquet parsed too, or None."""
        return self._read_run(run_id, marker)[1]

    def _read_run(
        self, run_id: str, marker: Any, names: Sequence[str] | None = None
    ) -> tuple[dict[str, pd.DataFrame], Damage | None]:
        """(tables, None) of a finished run (all, or those of ``names`` it has), or ({}, why
        it is damaged)."""
        reason = self.damage(run_id, marker)
        if reason is not None:
            return {}, reason
        return self._parse(run_id, marker, names)

    def _parse(
        self, run_id: str, marker: Any, names: Sequence[str] | None = None
    ) -> tuple[dict[str, pd.DataFrame], Damage | None]:
        """The Parquet tables of a run whose files are sound, or ({}, the unparsable one)."""
        frames = {}
        for name in (
            marker["tables"] if names is None else sorted(set(names) & set(marker["tables"]))
        ):
            path = table_path(self.run_folder(run_id), name)
            try:
                frames[name] = pd.read_parquet(path)
            except (OSError, ValueError) as error:
                return {}, Damage(path, f"not readable as Parquet ({type(error).__name__})")
        return frames, None


def _marker(path: Path) -> Any:
    """The completion marker at ``path``, or None when it cannot be read as JSON."""
    try:
        return read_json(path)
    except PhbenchError:
        return None
