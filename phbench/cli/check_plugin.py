"""``phbench check-plugin NAME``: run the contract kit on installed plugins.

Every case that involves a named plugin runs (a system on every backend and with every
controller, a controller on every system, a backend with everything, a learned model on
every system: on the reference backend or the backends named with it, and its parity on
every backend), and one table row per case says pass, fail (with the property and where it
failed), skip (why) or not run (the failed check it depends on, and why). "Every" means the
built-ins and the other plugins of the named plugins' own distributions
(``phbench.testing.cases.matrix_registry``), so the cases, their time and their verdicts do
not depend on unrelated installed plugins; ``--all`` widens the matrix to every installed
plugin (and, with no name, checks every one of them). Exit status 0 when nothing failed or
went unrun, 1 otherwise; an unknown name is a user error (status 2), which says why when an
entry point of that name provides no plugin.
"""

from __future__ import annotations

import argparse
import sys
import time

from phbench.cli.table import format_table
from phbench.errors import PluginError
from phbench.registry import KINDS, Registry, default_registry


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from phbench.testing.cases import CHECKS

    parser = subparsers.add_parser(
        "check-plugin", help="run the plugin contract kit and print a pass/fail table"
    )
    parser.add_argument("names", nargs="*", metavar="NAME", help="plugin names (phbench list)")
    parser.add_argument(
        "--all",
        action="store_true",
        help="against every installed plugin, not only the built-ins and the named plugins' "
        "own packages; with no NAME, check every installed plugin",
    )
    parser.add_argument(
        "--check",
        action="append",
        choices=sorted(CHECKS),
        metavar="CHECK",
        help=f"only this check (repeatable): {', '.join(CHECKS)}",
    )
    parser.set_defaults(run=run)


def _known(registry: Registry, name: str) -> None:
    """Raise unless ``name`` is a plugin; an entry point of that name that provides none
    is named with the reason."""
    if any(name in registry.names(kind) for kind in KINDS):
        return
    if name in registry.problems:
        raise PluginError(f"no plugin named {name!r}: the {registry.problems[name]}")
    known = ", ".join(sorted({n for kind in KINDS for n in registry.names(kind)}))
    raise PluginError(f"no plugin named {name!r} (known: {known})")


def run(args: argparse.Namespace) -> int:
    from phbench.testing import contract_cases, matrix_registry, run_case

    installed = default_registry()
    if not args.names and not args.all:
        raise PluginError("name at least one plugin (see `phbench list`) or pass --all")
    for name in args.names:
        _known(installed, name)
    under_test = args.names or None
    registry = matrix_registry(installed, under_test, installed=args.all)
    cases = contract_cases(registry, under_test)
    cases = [case for case in cases if args.check is None or case.check in args.check]
    shown = ", ".join(args.names) or "every plugin"
    if args.names and not args.all:
        own = "its own package" if len(args.names) == 1 else "their own packages"
        shown += f" against the built-ins and {own}"
    print(f"checking {shown}: {len(cases)} cases", file=sys.stderr)
    start = time.perf_counter()
    results = []
    for case in cases:
        results.append(run_case(case, registry))
        symbol = {"pass": ".", "fail": "F", "skip": "s", "not run": "-"}[results[-1].status]
        print(symbol, end="", file=sys.stderr)
        sys.stderr.flush()
    print(file=sys.stderr)
    rows = [(r.case.check, r.case.id, r.status, f"{r.seconds:.2f}", r.reason) for r in results]
    print(format_table(("check", "case", "result", "seconds", "reason"), rows))
    statuses = ("pass", "fail", "skip", "not run")
    counts = {status: sum(r.status == status for r in results) for status in statuses}
    not_run = f", {counts['not run']} not run" if counts["not run"] else ""
    print(
        f"{counts['pass']} passed, {counts['fail']} failed, {counts['skip']} skipped{not_run} "
        f"in {time.perf_counter() - start:.1f} s"
    )
    return 1 if counts["fail"] or counts["not run"] else 0
