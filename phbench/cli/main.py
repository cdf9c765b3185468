"""Entry point of the ``phbench`` command: parses arguments and reports user errors.

Each sub-command lives in its own module with ``add_parser(subparsers)`` and ``run(args)``.
User mistakes (``PhbenchError``) print one line ``error: ...`` per problem and exit with
status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from phbench import __version__
from phbench.cli import (
    certify,
    check_plugin,
    docs,
    leaderboard,
    list_plugins,
    new_plugin,
    plot,
    report,
    robust,
    single_run,
    store,
    summary,
    sweep,
    validate,
)
from phbench.errors import PhbenchError

#: The commands in the order of ``phbench --help``; ``single_run`` adds one command per
#: experiment kind that declares one (simulate, fit-model, train-policy, colearn).
COMMANDS = (
    list_plugins,
    single_run,
    sweep,
    validate,
    summary,
    store,
    report,
    leaderboard,
    plot,
    certify,
    robust,
    docs,
    check_plugin,
    new_plugin,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="phbench",
        description="Benchmarks for co-learning port-Hamiltonian models and "
        "optimal energy-shaping controllers.",
    )
    parser.add_argument("--version", action="version", version=f"phbench {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(subparsers)
    return parser


def _format_warning(message, category, filename, lineno, line=None) -> str:  # type: ignore[no-untyped-def]
    return f"warning: {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    warnings.formatwarning = _format_warning
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = int(args.run(args) or 0)
        sys.stdout.flush()  # inside the try: a reader that left is seen here
        return status
    except PhbenchError as error:
        for line in str(error).splitlines():  # several problems: one line each
            print(f"error: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader left (`phbench ... | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
