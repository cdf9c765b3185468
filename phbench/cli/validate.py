"""``phbench validate CONFIG``: check a sweep file and count its runs, running nothing."""

from __future__ import annotations

import argparse
from pathlib import Path

from phbench.sweep.config import DEFAULT_RESULTS, load_config
from phbench.sweep.expand import expand


def add_results_option(parser: argparse.ArgumentParser) -> None:
    """``--results DIR``: the folder every sweep's output must stay inside."""
    parser.add_argument(
        "--results",
        type=Path,
        default=DEFAULT_RESULTS,
        help=f"results folder; the sweep's output must lie inside it (default {DEFAULT_RESULTS})",
    )


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "validate", help="validate a sweep config and print how many runs it expands to"
    )
    parser.add_argument("config", type=Path, help="sweep config (YAML)")
    add_results_option(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    folder = config.output_folder(str(args.config), args.results)
    runs = expand(config, str(args.config))
    kind = config.experiment.kind
    print(f"{args.config}: ok, {len(runs)} runs of experiment {kind!r} -> {folder}")
    return 0
