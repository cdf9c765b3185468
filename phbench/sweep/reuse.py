"""Finished runs copied from other results folders instead of being computed again.

A run id is a hash of the run's whole spec and of the versions of the code that computes
it (``phbench.sweep.spec``), so two configs that contain the same run (same plant, task,
backend, options and seed) give it the same id: a suite task and the archived config whose
settings it shares, or two studies of one model class. ``phbench sweep CONFIG --reuse ROOT``
copies each run of the sweep that its folder lacks from any results folder under ``ROOT``
that holds it finished and sound (every file of its marker present, of the marker's size
and SHA-256, its tables readable), and verifies the copy again in its new place. A run
found nowhere is computed as usual.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Sequence
from pathlib import Path

from phbench.errors import PhbenchError
from phbench.sweep.files import read_json
from phbench.sweep.store import MARKER, RUNS_FOLDER, Store


def finished_under(roots: Sequence[Path]) -> dict[str, Path]:
    """run_id -> the results folder (store root) of its first finished copy under
    ``roots``, in the order of the roots, then of the paths."""
    found: dict[str, Path] = {}
    for root in roots:
        for marker in sorted(Path(root).glob(f"**/{RUNS_FOLDER}/*/{MARKER}")):
            found.setdefault(marker.parent.name, marker.parent.parent.parent)
    return found


def _sound_copy(source: Store, run_id: str) -> bool:
    """Whether ``source`` holds ``run_id`` finished with every file intact and readable."""
    try:
        marker = read_json(source.run_folder(run_id) / MARKER)
    except PhbenchError:  # an unreadable marker: not a run to copy
        return False
    return source.verify(run_id, marker) is None


def reuse_runs(store: Store, run_ids: Iterable[str], roots: Sequence[Path]) -> list[str]:
    """Copy into ``store`` every run of ``run_ids`` that it lacks (no folder at all) from a
    sound finished copy under ``roots``; the ids copied. A copy that does not verify in its
    new place is removed again."""
    if not roots:
        return []
    found = finished_under(roots)
    copied = []
    for run_id in run_ids:
        source_root = found.get(run_id)
        target = store.run_folder(run_id)
        if source_root is None or target.exists() or source_root.resolve() == store.root.resolve():
            continue
        source = Store(source_root)
        if not _sound_copy(source, run_id):
            continue
        store.runs.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(f".{run_id}.copying")
        shutil.rmtree(partial, ignore_errors=True)
        shutil.copytree(source.run_folder(run_id), partial)
        partial.rename(target)
        if _sound_copy(store, run_id):
            copied.append(run_id)
        else:
            store.forget(run_id)
    return copied
