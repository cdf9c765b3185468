"""``phbench report FOLDER``: comparison tables of a sweep and ``report.md`` with its figures.

Groups the runs by ``--by`` spec columns (default: the swept ones but the seed) and writes
``table.md``, ``table.tex`` and ``table.csv`` (``--format``) and ``report.md`` to ``--out``
(default ``FOLDER/report``), with ``--html DIR`` also the results page ``DIR/index.html``;
prints the Markdown table. See docs/reports.md.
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
    parser.add_argument(
        "--compare",
        metavar="COLUMN=A,B",
        help="paired comparison of the runs with COLUMN=A against COLUMN=B on the same seeds "
        "and test states (e.g. controller=oes,pd_plus): difference, ratio, P(A better), verdict",
    )
    parser.add_argument(
        "--training",
        action="store_true",
        help="also the training-length table: effort and success against optimizer steps "
        "over seeds, with the convergence rule (runs with option checkpoints)",
    )
    parser.add_argument(
        "--model-error",
        action="store_true",
        help="also the learned-model table: each group's final model's error on its policy's "
        "closed loop and on step-excited data, over seeds (colearn runs)",
    )
    parser.add_argument(
        "--plants",
        choices=("run", "drawn"),
        default="run",
        help="score the test episodes on each run's own plant (default) or on the plants "
        "drawn from the system's distribution (robust_episodes, option robust_plants)",
    )
    parser.add_argument(
        "--html",
        type=Path,
        metavar="DIR",
        help="also a self-contained HTML results page, DIR/index.html: the tables, figures, "
        "runs by group and the runs' provenance",
    )
    add_bootstrap_and_html(parser, resamples=1000)
    parser.set_defaults(run=run)


def add_bootstrap_and_html(parser: argparse.ArgumentParser, resamples: int) -> None:
    """``--resamples`` and ``--seed`` of the bootstrap; ``--html`` is the caller's."""
    parser.add_argument("--resamples", type=int, default=resamples, help="bootstrap resamples")
    parser.add_argument("--seed", type=int, default=0, help="bootstrap seed")


def check_bootstrap_and_html(args: argparse.Namespace) -> None:
    """One-line errors, before any work: ``--resamples`` below 1, an ``--html`` that is a
    file or lies under one."""
    from phbench.report.html_page import check_directory

    if args.resamples < 1:
        raise PhbenchError(f"--resamples must be >= 1, got {args.resamples}")
    if args.html is not None:
        check_directory(args.html)


def run(args: argparse.Namespace) -> int:
    from phbench.report.compare import parse_compare
    from phbench.report.data import grouping, load_results
    from phbench.report.document import check_formats, write_report

    check_bootstrap_and_html(args)
    formats = check_formats(args.format)
    results = load_results(args.folder).on_plants(args.plants)
    by = grouping(results, args.by)
    compare = parse_compare(results, args.compare) if args.compare else None
    if compare is not None and compare.column not in by:
        by = [*by, compare.column]
    out = args.out if args.out is not None else args.folder / "report"
    figures = args.figures if args.figures is not None else args.folder / "figures"
    markdown, compared, written = write_report(
        results,
        by,
        formats,
        out,
        figures,
        resamples=args.resamples,
        seed=args.seed,
        compare=compare,
    )
    print(markdown, end="")
    if compared:
        print("\n" + compared, end="")
    if args.training:
        from phbench.report.training import markdown_training, training_table

        text = markdown_training(training_table(results, by), by)
        (out / "training.md").write_text(text)
        print("\n" + text, end="")
        written.append(out / "training.md")
    if args.model_error:
        from phbench.report.model_error import markdown_model_error, model_error_table

        options = {"resamples": args.resamples, "seed": args.seed}
        text = markdown_model_error(model_error_table(results, by, **options), by)
        (out / "model_error.md").write_text(text)
        print("\n" + text, end="")
        written.append(out / "model_error.md")
    if args.html is not None:
        from phbench.report.html_report import write_html

        options = {"resamples": args.resamples, "seed": args.seed, "compare": compare}
        written.append(write_html(results, by, args.html, figures, **options))
    for path in written:
        print(f"wrote {path}")
    return 0
