"""How reading a results store scales with its run count, run by run and from its
compacted copy (``phbench.sweep.compaction``).

The runs of one real sweep of ``--seed-runs`` tiny ``simulate`` runs are cloned into stores
of each of ``--sizes`` runs (run i: seed run i mod the count's tables under an id of its
own). Seconds of one call each: ``write_s``, ``summary_s`` (run by run; not above
``--by-run-limit``), ``compact_s``, ``summary_compacted_s``, ``load_compacted_s`` (every
table), ``command_s`` (``phbench summary`` in a new process), ``recompact_s`` (after 1 % new
runs); ``speedup`` = summary_s / summary_compacted_s.
"""

from __future__ import annotations

import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from benchmarks.harness import benchmark_parser, phbench_command, start, time_call, timed_sweep
from benchmarks.sweep_throughput import small_sweep
from phbench.results import summary
from phbench.sweep.executors import InProcess
from phbench.sweep.spec import RunOutcome
from phbench.sweep.store import Store

NAME = "store-scale"


def clone(tables: dict[str, pd.DataFrame], index: int) -> RunOutcome:
    """Run ``index``: the tables of seed run ``index`` mod their count, under its own id."""
    seeds = sorted(tables["runs"]["run_id"])
    source, run_id = seeds[index % len(seeds)], f"{index:016x}"
    parts = {}
    for name, table in tables.items():
        part = table[table["run_id"] == source].copy()
        part["run_id"] = run_id
        parts[name] = part
    parts["runs"]["seed"] = index
    return RunOutcome(run_id, "ok", "", 0.0, parts)


def measure(
    tables: dict[str, pd.DataFrame], runs: int, root: Path, by_run_limit: int
) -> dict[str, Any]:
    """The row of a store of ``runs`` clones in ``root`` (see the module)."""
    store = Store(root)
    ids: list[str] = []

    def write(first: int, last: int) -> None:
        for index in range(first, last):
            outcome = clone(tables, index)
            store.write(outcome)
            ids.append(outcome.run_id)
        store.write_manifest({"name": "store-scale", "swept": ["seed"], "run_ids": ids})

    write_s = time_call(lambda: write(0, runs))
    by_run = time_call(lambda: summary(root)) if runs <= by_run_limit else None
    compact_s = time_call(store.compact)
    compacted = time_call(lambda: summary(root))
    load_s = time_call(store.load)
    command = phbench_command("summary", str(root))
    command_s = time_call(lambda: subprocess.run(command, check=True, capture_output=True))
    write(runs, runs + max(1, runs // 100))
    recompact_s = time_call(store.compact)
    return {
        "runs": runs,
        "write_s": round(write_s, 2),
        "summary_s": round(by_run, 3) if by_run is not None else f"not timed (> {by_run_limit})",
        "compact_s": round(compact_s, 2),
        "summary_compacted_s": round(compacted, 3),
        "load_compacted_s": round(load_s, 3),
        "command_s": round(command_s, 2),
        "recompact_s": round(recompact_s, 2),
        "speedup": round(by_run / compacted, 1) if by_run is not None else "-",
    }


def main(argv: Sequence[str] | None = None) -> None:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100,1000,10000", help="store run counts, a,b,...")
    parser.add_argument("--seed-runs", type=int, default=8)
    parser.add_argument("--by-run-limit", type=int, default=10000)
    invocation = start(parser, argv)
    args = invocation.args
    with tempfile.TemporaryDirectory() as folder:
        tables = timed_sweep(small_sweep(args.seed_runs, 0.2), InProcess(), None).tables
        rows = []
        for runs in (int(size) for size in args.sizes.split(",")):
            rows.append(measure(tables, runs, Path(folder) / f"store-{runs}", args.by_run_limit))
            print(rows[-1], flush=True)
    invocation.write(
        NAME, "Store load time against run count", rows, list(rows[0]),
        f"stores of cloned tiny simulate runs ({args.seed_runs} real seed runs; tables: "
        f"{', '.join(sorted(tables))}); seconds of one call each",
        "`summary_s` reads run by run, `summary_compacted_s` from the compacted copy; "
        "`speedup` is their ratio in this run",
    )  # fmt: skip


if __name__ == "__main__":
    main()
