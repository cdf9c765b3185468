"""``phbench report FOLDER``: comparison tables of a sweep and ``report.md`` with its figures.

Groups the runs by ``--by`` spec columns (default: the swept ones but the seed) and writes
``table.md``, ``table.tex`` and ``table.csv`` (``--format``) and ``report.md`` to ``--out``
(default ``FOLDER/report``); prints the Markdown table. See docs/reports.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from phbench.errors import PhbenchError


def split_list(text: str) -> list[str]:
    """``a,b`` -> [``a``, ``b``] (blanks dropped)."""
    return [part.strip() for part in text.split(",") if part.strip()]


def add_folder_and_by(parser: argparse.ArgumentParser) -> None:
    """The results folder and ``--by COLUMNS``, shared by ``report`` and ``plot``."""
    parser.add_argument("folder", type=Path, help="results folder of a sweep")
    parser.add_argument(
        "--by",
        type=split_list,
        metavar="COLUMNS",
        help="group runs by these spec columns, comma-separated, full or short names "
        "(controller, system, paradigm, rho, ...; default: the swept columns but seed)",
    )


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "report", help="comparison tables (Markdown, LaTeX, CSV) and report.md of a sweep"
    )
    add_folder_and_by(parser)
    parser.add_argument(
        "--format",
        type=split_list,
        default=["md", "tex", "csv"],
        metavar="FORMATS",
        help="table formats, comma-separated: md, tex, csv (default all)",
    )
    parser.add_argument("--out", type=Path, metavar="DIR", help="default FOLDER/report")
    parser.add_argument(
        "--figures",
        type=Path,
        metavar="DIR",
        help="figures to embed in report.md (default FOLDER/figures, from phbench plot)",
    )
    parser.add_argument("--resamples", type=int, default=1000, help="bootstrap resamples")
    parser.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.report.data import grouping, load_results
    from phbench.report.document import check_formats, write_report
    from phbench.report.tables import markdown_table

    if args.resamples < 1:
        raise PhbenchError(f"--resamples must be >= 1, got {args.resamples}")
    formats = check_formats(args.format)
    results = load_results(args.folder)
    by = grouping(results, args.by)
    out = args.out if args.out is not None else args.folder / "report"
    figures = args.figures if args.figures is not None else args.folder / "figures"
    table, written = write_report(
        results, by, formats, out, figures, resamples=args.resamples, seed=args.seed
    )
    print(markdown_table(table, by), end="")
    for path in written:
        print(f"wrote {path}")
    return 0
