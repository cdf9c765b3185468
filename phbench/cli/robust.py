"""``phbench robust FOLDER``: score the policies of a sweep's runs over drawn plants.

For every finished run: the stored ``robust_episodes`` table, or, when the run has none (or
``--force``), the policy scored now over ``--plants`` plants drawn from the system's
distribution, one per test state, and written into its folder
(``phbench.sweep.backfill``), as option ``robust_plants`` does during a run. Prints one line
per run: plants, success rate, diverged rate and mean effort. ``phbench report FOLDER
--plants drawn`` then compares the runs over those plants.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from phbench.errors import PhbenchError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "robust", help="score the policies of a sweep's runs over plants drawn from the system"
    )
    parser.add_argument("folder", type=Path, help="a sweep's results folder or one run's folder")
    parser.add_argument("--plants", type=int, default=1000, help="plants drawn (default 1000)")
    parser.add_argument("--force", action="store_true", help="score runs that have a table again")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.cli.table import format_table
    from phbench.sweep.backfill import score_folder

    if args.plants < 1:
        raise PhbenchError(f"--plants must be at least 1, got {args.plants}")
    outcomes = score_folder(args.folder, args.plants, force=args.force)
    rows = []
    for run_id, outcome in outcomes.items():
        if isinstance(outcome, pd.DataFrame):
            rows.append(
                [
                    run_id,
                    str(len(outcome)),
                    f"{outcome['success'].mean():.3f}",
                    f"{outcome['diverged'].mean():.3f}",
                    f"{outcome['effort_u2'].mean():.4g}",
                ]
            )
    if rows:
        header = ["run", "plants", "success", "diverged", "effort_u2 mean"]
        print(format_table(header, rows))
    for run_id, outcome in outcomes.items():
        if isinstance(outcome, str):
            print(f"{run_id}: not scored ({outcome})")
    return 0
