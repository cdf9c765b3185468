"""The state of a results archive: per sweep folder, how many of its runs have finished, on
how many seeds, made by which code, and its size on disk.

``archive_table(root)`` reads every sweep folder directly under ``root`` (a folder with a
``sweep.json``): ``folder``, ``runs`` (finished) of ``planned`` (the run ids of the last
sweep), ``seeds`` (distinct training seeds among the finished runs), ``status`` counts,
``commits`` (the short git commits in the runs' provenance, ``+dirty`` when a run was made
from uncommitted changes), ``code`` (``current`` when every run was made by today's version
of its experiment kind, else the versions that made them: a change of what a kind computes
bumps its version, and such a folder awaits its rerun) and ``size_mb`` (every file of the
folder, in MB = 10^6 bytes).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from phbench.sweep.compaction import FOLDER as COMPACTED
from phbench.sweep.store import MANIFEST, Store

COMMIT = "provenance.git_commit"
DIRTY = "provenance.git_dirty"
VERSIONS = "provenance.versions"


def folder_size(folder: Path) -> int:
    """Bytes of every file below ``folder`` but its compacted copy (a second copy of the
    same rows, rebuilt by ``phbench sweep`` and not archived)."""
    copy = folder / COMPACTED
    return sum(
        path.stat().st_size
        for path in folder.rglob("*")
        if path.is_file() and copy not in path.parents
    )


def _commits(runs: pd.DataFrame) -> str:
    if COMMIT not in runs:
        return "–"
    dirty = runs[DIRTY].astype(bool) if DIRTY in runs else pd.Series(False, index=runs.index)
    names = {
        f"{commit[:7]}{'+dirty' if flag else ''}"
        for commit, flag in zip(runs[COMMIT].fillna(""), dirty, strict=True)
    }
    return ", ".join(sorted(names))


def _code(runs: pd.DataFrame) -> str:
    """``current``, or the kind versions that made the runs against today's (see the module)."""
    from phbench.experiments.base import get_kind

    if VERSIONS not in runs:
        return "–"
    made = {json.loads(text)["experiment"] for text in runs[VERSIONS].dropna()}
    today = set()
    for version in made:
        name = version.rsplit(" ", 1)[0]
        today.add(f"{name} {get_kind(name).version}")
    if made <= today:
        return "current"
    return f"{', '.join(sorted(made))} (now {', '.join(sorted(today))})"


def archive_table(root: Path) -> pd.DataFrame:
    """One row per sweep folder under ``root`` (see the module), sorted by name."""
    rows = []
    for folder in sorted(path.parent for path in root.glob(f"*/{MANIFEST}")):
        store = Store(folder)
        planned = len((store.manifest() or {}).get("run_ids", []))
        runs = store.read(["runs"]).tables.get("runs", pd.DataFrame())  # only what it counts
        status = runs["status"].value_counts().to_dict() if len(runs) else {}
        rows.append(
            {
                "folder": folder.name,
                "runs": len(runs),
                "planned": planned,
                "seeds": int(runs["seed"].nunique()) if len(runs) else 0,
                "status": ", ".join(f"{k} {v}" for k, v in sorted(status.items())) or "–",
                "commits": _commits(runs) if len(runs) else "–",
                "code": _code(runs) if len(runs) else "–",
                "size_mb": folder_size(folder) / 1e6,
            }
        )
    return pd.DataFrame(rows)


def markdown_archive(table: pd.DataFrame) -> str:
    """The archive table in Markdown, with the total size below."""
    lines = [
        "| folder | finished runs | seeds | status | made by commit | kind version | size |",
        "|---|---:|---:|---|---|---|---:|",
    ]
    for _, row in table.iterrows():
        lines.append(
            f"| `{row['folder']}` | {row['runs']} of {row['planned']} | {row['seeds']} | "
            f"{row['status']} | {row['commits']} | {row['code']} | {row['size_mb']:.1f} MB |"
        )
    total = table["size_mb"].sum() if len(table) else 0.0
    folders = f"{len(table)} folder" + ("" if len(table) == 1 else "s")
    return "\n".join(lines) + f"\n\nTotal: {total:.1f} MB in {folders}.\n"
