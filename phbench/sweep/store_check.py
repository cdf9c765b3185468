"""What is wrong in a results folder: its damaged runs and its unfinished ones.

A finished run is verified as loading verifies it (sizes, checksums, Parquet), one run at a
time. A run is unfinished when the sweep planned it (``sweep.json``) or a folder of it
exists, but it has no completion marker: not started, running (a live claim) or
interrupted. Damaged and unfinished runs alike are run by the next ``phbench sweep``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from phbench.errors import PhbenchError
from phbench.sweep.locks import CLAIM, describe
from phbench.sweep.store import MANIFEST, MARKER, Store

DAMAGED = "damaged"
UNFINISHED = "unfinished"


@dataclass(frozen=True)
class Problem:
    """One run that is not finished and sound: its status, the file at fault and why."""

    run_id: str
    status: str
    path: Path
    reason: str


@dataclass(frozen=True)
class Checked:
    """A results folder's count of finished runs (sound or damaged) and its problems."""

    finished: int
    problems: list[Problem]

    @property
    def damaged(self) -> int:
        return sum(problem.status == DAMAGED for problem in self.problems)

    @property
    def unfinished(self) -> int:
        return len(self.problems) - self.damaged


def open_store(folder: Path) -> Store:
    """The store at ``folder``; an error when it is no results folder of a sweep."""
    store = Store(Path(folder))
    if not store.root.is_dir():
        raise PhbenchError(f"{folder}: no such results folder")
    if not (store.root / MANIFEST).is_file() and not store.runs.is_dir():
        raise PhbenchError(f"{folder}: not a results folder (no {MANIFEST}, no runs/)")
    return store


def _unfinished_reason(folder: Path) -> str:
    if not folder.is_dir():
        return "not started"
    claim = describe(folder / CLAIM)
    return f"no completion marker ({claim})" if claim else "no completion marker (interrupted)"


def check_store(store: Store) -> Checked:
    """Verify every finished run of ``store`` and list the unfinished ones."""
    markers = store.markers()
    problems = []
    for run_id, marker in markers.items():
        damage = store.verify(run_id, marker)
        if damage is not None:
            problems.append(Problem(run_id, DAMAGED, damage.path, damage.reason))
    planned = set((store.manifest() or {}).get("run_ids", []))
    present = {path.name for path in store.runs.glob("*/")} if store.runs.is_dir() else set()
    for run_id in sorted((planned | present) - set(markers)):
        folder = store.run_folder(run_id)
        problems.append(Problem(run_id, UNFINISHED, folder / MARKER, _unfinished_reason(folder)))
    return Checked(len(markers), problems)
