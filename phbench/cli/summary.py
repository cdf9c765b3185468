"""``phbench summary FOLDER``: the summary table of a sweep's results; CSV on request."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("summary", help="summarise a sweep's results folder")
    parser.add_argument("folder", type=Path, help="results folder of a sweep")
    parser.add_argument("--csv", type=Path, metavar="DIR", help="also write every table as CSV")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.results import export_csv, summary

    print(summary(args.folder))
    if args.csv is not None:
        for path in export_csv(args.folder, args.csv):
            print(f"wrote {path}")
    return 0
