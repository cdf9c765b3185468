"""``phbench store check FOLDER``: the damaged and unfinished runs of a results folder.

Prints one line per run that is damaged or unfinished (run id, status, file, reason), then
the counts. Exit status 0 when no run is damaged (unfinished runs are resumed by the next
``phbench sweep``), 1 when one is, 2 when FOLDER is no results folder.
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


def run_check(args: argparse.Namespace) -> int:
    from phbench.sweep.store_check import check_store, open_store

    checked = check_store(open_store(args.folder))
    for problem in checked.problems:
        print(f"{problem.run_id}  {problem.status:<10}  {problem.path}  {problem.reason}")
    tail = "; `phbench sweep` runs them again" if checked.problems else "; all well"
    counts = f"{checked.finished - checked.damaged} sound, {checked.damaged} damaged"
    print(f"{args.folder}: {counts}, {checked.unfinished} unfinished{tail}")
    return 1 if checked.damaged else 0
