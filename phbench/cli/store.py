"""``phbench store check|compact FOLDER``: inspect or compact a sweep's results folder.

``check`` prints one line per run that is damaged or unfinished (run id, status, file,
reason), then the counts. Exit status 0 when no run is damaged (unfinished runs are resumed
by the next ``phbench sweep``), 1 when one is, 2 when FOLDER is no results folder.

``compact`` writes the folder's compacted copy (``phbench.sweep.compaction``, what a sweep
does at its end), for a store written before copies existed or by a sweep that was
stopped; it prints how many runs the copy holds.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("store", help="inspect a sweep's results folder")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    check = actions.add_parser(
        "check", help="verify every finished run; list damaged and unfinished runs"
    )
    check.add_argument("folder", type=Path, help="results folder of a sweep")
    check.set_defaults(run=run_check)
    compact = actions.add_parser(
        "compact", help="write the compacted copy: each table in one file, fast to load"
    )
    compact.add_argument("folder", type=Path, help="results folder of a sweep")
    compact.set_defaults(run=run_compact)


def run_check(args: argparse.Namespace) -> int:
    from phbench.sweep.store_check import check_store, open_store

    checked = check_store(open_store(args.folder))
    for problem in checked.problems:
        print(f"{problem.run_id}  {problem.status:<10}  {problem.path}  {problem.reason}")
    tail = "; `phbench sweep` runs them again" if checked.problems else "; all well"
    counts = f"{checked.finished - checked.damaged} sound, {checked.damaged} damaged"
    print(f"{args.folder}: {counts}, {checked.unfinished} unfinished{tail}")
    return 1 if checked.damaged else 0


def run_compact(args: argparse.Namespace) -> int:
    from phbench.sweep.store_check import open_store

    held = open_store(args.folder).compact()
    print(f"{args.folder}: compacted copy of {held} sound finished runs")
    return 0
