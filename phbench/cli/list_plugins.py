"""``phbench list``: every plugin with its kind, name, distribution and version."""

from __future__ import annotations

import argparse

from phbench.cli.table import format_table
from phbench.registry import KINDS, default_registry


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("list", help="list installed plugins")
    parser.add_argument("--kind", choices=KINDS, help="only this kind")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    registry = default_registry()
    rows = [info for info in registry.all() if args.kind in (None, info.kind)]
    header = ("kind", "name", "distribution", "version", "entry point")
    print(
        format_table(
            header,
            [(info.kind, info.name, info.distribution, info.version, info.source) for info in rows],
        )
    )
    return 0
