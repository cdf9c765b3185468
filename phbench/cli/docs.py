"""``phbench docs [--check] [FILES]``: regenerate the result tables in the Markdown docs.

Every ``<!-- phbench report ... -->`` block of README.md and docs/*.md (or of FILES) is
rewritten from its command, run on the committed results archive
(``phbench.report.generated``). ``--check`` writes nothing and exits 1 naming every block
whose committed text differs from what its command generates.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "docs", help="regenerate the result tables in README.md and docs/*.md from the archive"
    )
    parser.add_argument("files", nargs="*", type=Path, help="Markdown files (default: all)")
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if stale")
    parser.add_argument(
        "--root", type=Path, default=Path("."), help="folder the blocks' paths start from"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.report.generated import markdown_files, regenerate_files

    files = args.files or markdown_files(args.root)
    stale = regenerate_files(files, args.root, write=not args.check)
    for block in stale:
        verb = "stale" if args.check else "updated"
        print(f"{block.path}:{block.line}: {verb}: phbench {block.command}")
    print(f"{len(files)} files, {len(stale)} {'stale' if args.check else 'updated'} blocks")
    return 1 if args.check and stale else 0
