"""``phbench certify FOLDER``: stability certificates of the runs of a sweep (or one run).

For every finished run: the stored ``certificates`` table, or, when the run has none (or
``--force``), the certificate computed now from its stored parameters and written into its
folder (``phbench.sweep.backfill``), with ``--states`` the most states its sublevel sets
are split on. While it goes it prints a line per run to stderr ("[2/4] run ID: computed in
3.1 s: maxima over ... samples; certified share over ..."); then one line per run
(``phbench.certify.summary``) to stdout; see docs/certificates.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from phbench.errors import PhbenchError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "certify", help="stability certificates of a sweep's runs (or of one run folder)"
    )
    parser.add_argument("folder", type=Path, help="a sweep's results folder or one run's folder")
    parser.add_argument("--force", action="store_true", help="recompute stored certificates")
    parser.add_argument(
        "--states",
        type=int,
        default=None,
        help="most states the sublevel sets are split on, for the certificates computed now: "
        "the lattice when it fits, else this many quasi-random states (default: the run's "
        "settings; docs/certificates.md)",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.certify.domain import MIN_STATES
    from phbench.certify.summary import summary_table
    from phbench.cli.table import format_table
    from phbench.sweep.backfill import certify_folder

    if args.states is not None and args.states < MIN_STATES:
        raise PhbenchError(f"--states must be at least {MIN_STATES}, got {args.states}")
    outcomes = certify_folder(args.folder, args.force, args.states, _progress)
    tables = [table for table in outcomes.values() if isinstance(table, pd.DataFrame)]
    if tables:
        summary = summary_table(pd.concat(tables, ignore_index=True)).reset_index()
        rows = [[_cell(value) for value in row] for row in summary.itertuples(index=False)]
        print(format_table(list(summary.columns), rows))
    for run_id, outcome in outcomes.items():
        if isinstance(outcome, str):
            print(f"{run_id}: no certificate ({outcome})")
    return 0


def _progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _cell(value: object) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)
