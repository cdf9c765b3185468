"""``phbench leaderboard``: every controller scored on the standard suite (docs/leaderboard.md).

Without ``--controller`` it reads the built-in baselines' runs from the archive and runs
nothing. ``--controller NAME`` (repeatable) first runs that controller's missing runs of
every suite task into ``--results`` (resumable: a rerun picks up what is missing), then
scores it beside the baselines. Prints the Markdown leaderboard and writes it to ``--out``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING

from phbench.cli.report import add_bootstrap_and_html, check_bootstrap_and_html
from phbench.errors import PhbenchError

if TYPE_CHECKING:
    from phbench.sweep.suite import Suite

DEFAULT_SUITE = Path("configs/suite/v1")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "leaderboard", help="score controllers on the standard suite against the baselines"
    )
    parser.add_argument(
        "--suite", type=Path, default=DEFAULT_SUITE, help=f"suite folder (default {DEFAULT_SUITE})"
    )
    parser.add_argument(
        "--archive",
        type=Path,
        default=Path("evidence"),
        help="results root holding the baselines' suite runs (default evidence)",
    )
    parser.add_argument(
        "--results",
        type=Path,
        default=Path("results"),
        help="results root for the scored controllers' suite runs (default results)",
    )
    parser.add_argument(
        "--controller",
        action="append",
        default=[],
        metavar="NAME",
        help="an installed controller plugin to score (repeatable); its missing suite runs "
        "are run first",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="worker processes for the missing runs (default: number of cores)",
    )
    parser.add_argument("--out", type=Path, metavar="DIR", help="default RESULTS/leaderboard")
    parser.add_argument(
        "--html",
        type=Path,
        metavar="DIR",
        help="also a self-contained HTML page of the leaderboard, DIR/index.html",
    )
    add_bootstrap_and_html(parser, resamples=2000)
    parser.set_defaults(run=run)


def _run_missing(suite: Suite, controllers: list[str], results: Path, workers: int) -> None:
    """Every suite task's runs of ``controllers`` that ``results`` lacks."""
    from phbench.sweep.executors import make_executor
    from phbench.sweep.runner import run_sweep

    for task in suite.tasks:
        for controller in controllers:
            report = run_sweep(
                task.config_for([controller]),
                str(task.path),
                make_executor("local", workers),
                results,
            )
            if report.counts["lost"]:
                raise PhbenchError(
                    f"{task.name}: {report.counts['lost']} runs of {controller} lost; rerun "
                    "the command to resume"
                )


def run(args: argparse.Namespace) -> int:
    from phbench.report.leaderboard_document import leaderboard, markdown_leaderboard
    from phbench.sweep.suite import load_suite

    check_bootstrap_and_html(args)
    suite = load_suite(args.suite)
    known = set(suite.baselines)
    extra = [name for name in dict.fromkeys(args.controller) if name not in known]
    if extra:
        _run_missing(suite, extra, args.results, args.workers)
    board = leaderboard(
        suite, args.archive, args.results, extra, resamples=args.resamples, seed=args.seed
    )
    text = markdown_leaderboard(board)
    out = args.out if args.out is not None else args.results / "leaderboard"
    out.mkdir(parents=True, exist_ok=True)
    (out / "leaderboard.md").write_text(text)
    print(text, end="")
    print(f"wrote {out / 'leaderboard.md'}")
    if args.html is not None:
        from phbench.report.leaderboard_page import write_leaderboard_html

        print(f"wrote {write_leaderboard_html(board, args.html)}")
    return 0
