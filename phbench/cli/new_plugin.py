"""``phbench new-plugin NAME [--kind system|controller|backend|model] [--dir DIR]``: write
an installable plugin skeleton.

The package ``DIR/phbench-NAME`` holds a working plugin of the kind to edit (a plant, a
controller, a backend or a learned model; default a system), its ``phbench`` entry point, a
sweep config and tests (the contract kit and a test of its own); see
``phbench.cli.templates`` and docs/plugins.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from phbench.cli.templates import KINDS as TEMPLATES
from phbench.errors import PhbenchError
from phbench.registry import KINDS, default_registry


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("new-plugin", help="write a plugin package skeleton")
    parser.add_argument("name", help="the plugin name, e.g. rotor (a module and config name)")
    parser.add_argument(
        "--kind",
        choices=list(TEMPLATES),
        default="system",
        help="what the package provides: a system (default), a controller, a backend or a "
        "learned model (an experiment kind is a module of its own: docs/sweep.md, "
        "'Adding an experiment kind')",
    )
    parser.add_argument(
        "--dir", type=Path, default=Path("."), help="where to create phbench-NAME/ (default .)"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.cli.templates import write_skeleton

    registry = default_registry()
    for kind in KINDS:
        if args.name in registry.names(kind):
            origin = registry.info(kind, args.name).origin
            raise PhbenchError(f"a {kind} named {args.name!r} is already installed ({origin})")
    folder = write_skeleton(args.name, args.dir, args.kind)
    print(f"wrote {folder}/")
    print(f"next: pip install -e {folder} && phbench check-plugin {args.name}")
    return 0
