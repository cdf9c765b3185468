"""``phbench plot FOLDER``: the report figures of a sweep as PNG and PDF.

``--kind`` picks figure kinds (default all that apply); runs are grouped as in
``phbench report`` (``--by``). Writes to ``--out`` (default ``FOLDER/figures``) with the
index ``figures.json``. See docs/reports.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from phbench.cli.report import add_folder_and_by, split_list

KIND_HELP = (
    "phase, potential, damping, distributions, profiles, model_error, model_fit, convergence, "
    "data_efficiency, training, robustness, sensitivity, front, certificate"
)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("plot", help="figures of a sweep (PNG and PDF)")
    add_folder_and_by(parser)
    parser.add_argument(
        "--kind",
        type=split_list,
        metavar="KINDS",
        help=f"figure kinds, comma-separated (default all): {KIND_HELP}",
    )
    parser.add_argument("--out", type=Path, metavar="DIR", help="default FOLDER/figures")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.report.data import grouping, load_results
    from phbench.report.figures import check_kinds, plot

    kinds = check_kinds(args.kind)
    results = load_results(args.folder)
    by = grouping(results, args.by)
    out = args.out if args.out is not None else args.folder / "figures"
    entries, skipped, _ = plot(results, by, kinds, out)
    for entry in entries:
        print(f"wrote {out / entry['png']} (+ .pdf), {entry['title']}")
    for line in skipped:
        print(f"skipped {line}")
    return 0
