"""How reading a results store scales with its run count, run by run and from its
compacted copy (``phbench.sweep.compaction``).

A real sweep of ``--seed-runs`` tiny ``simulate`` runs (``benchmarks.sweep_throughput.
small_sweep``, planar on torch, batch 4) is run once; its runs are cloned into stores of
each size of ``--sizes`` (run i takes the tables of seed run i mod the seed-run count under
a run id of its own, written by ``Store.write`` as a sweep writes them). For each store:

- ``summary_s``: ``phbench summary`` (``phbench.results.summary``) read run by run;
- ``compact_s``: ``Store.compact()`` from scratch (what the sweep's end does the first time);
- ``summary_compacted_s``, ``load_compacted_s``: ``summary`` and loading every table
  (what ``report`` and ``plot`` read) with the compacted copy;
- ``command_s``: the command ``phbench summary STORE`` as a user types it (a new process:
  imports included), with the compacted copy;
- ``recompact_s``: ``compact`` again after 1 % new runs (a resumed sweep's end);
- ``speedup``: ``summary_s / summary_compacted_s``, both measured in the same run.

Run-by-run summaries of stores above ``--by-run-limit`` runs are not timed (they take
minutes); their cell says so.

    python -m benchmarks.store_scale [--sizes 100,1000,10000] [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import io
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pandas as pd

from benchmarks.common import provenance, write_results
from benchmarks.sweep_throughput import small_sweep
from phbench.results import summary
from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.runner import run_sweep
from phbench.sweep.spec import RunOutcome
from phbench.sweep.store import Store

BENCHMARK = "store-scale"
COLUMNS = (
    "runs",
    "write_s",
    "summary_s",
    "compact_s",
    "summary_compacted_s",
    "load_compacted_s",
    "command_s",
    "recompact_s",
    "speedup",
)


def seed_tables(folder: Path, runs: int) -> dict[str, pd.DataFrame]:
    """The tables of a real sweep of ``runs`` tiny simulate runs."""
    config = parse_config(small_sweep(runs, 0.2), "store-scale.yaml")
    report = run_sweep(config, "store-scale.yaml", InProcess(), folder, stream=io.StringIO())
    return Store(report.folder).load()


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


def phbench_script() -> str:
    """The ``phbench`` command of this interpreter's environment (beside ``python``, which
    need not be on PATH), else the one PATH finds."""
    beside = Path(sys.executable).parent / "phbench"
    return str(beside) if beside.is_file() else shutil.which("phbench") or "phbench"


def timed(call: Any) -> float:
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


def measure(tables: dict[str, pd.DataFrame], runs: int, root: Path, by_run_limit: int) -> dict:
    store = Store(root)
    ids = []

    def write(first: int, last: int) -> None:
        for index in range(first, last):
            outcome = clone(tables, index)
            store.write(outcome)
            ids.append(outcome.run_id)
        store.write_manifest({"name": "store-scale", "swept": ["seed"], "run_ids": ids})

    write_s = timed(lambda: write(0, runs))
    by_run = timed(lambda: summary(root)) if runs <= by_run_limit else None
    compact_s = timed(store.compact)
    compacted = timed(lambda: summary(root))
    load_s = timed(store.load)
    command = [phbench_script(), "summary", str(root)]
    command_s = timed(lambda: subprocess.run(command, check=True, capture_output=True))
    write(runs, runs + max(1, runs // 100))
    recompact_s = timed(store.compact)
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


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100,1000,10000")
    parser.add_argument("--seed-runs", type=int, default=8)
    parser.add_argument("--by-run-limit", type=int, default=10000)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = parser.parse_args(argv)
    machine = provenance()
    with tempfile.TemporaryDirectory() as folder:
        tables = seed_tables(Path(folder) / "seed", args.seed_runs)
        rows = []
        for runs in (int(size) for size in args.sizes.split(",")):
            rows.append(measure(tables, runs, Path(folder) / f"store-{runs}", args.by_run_limit))
            print(rows[-1], flush=True)
    notes = (
        f"Stores of cloned tiny simulate runs ({args.seed_runs} real seed runs; tables: "
        f"{', '.join(sorted(tables))}). Seconds of one call each, on this machine as loaded "
        "at the start (load_1m above). `summary_s` reads run by run, `summary_compacted_s` "
        "from the compacted copy; `speedup` is their ratio in this run."
    )
    print(
        write_results(
            args.out, BENCHMARK, machine, rows, COLUMNS, "Store load time against run count", notes
        )
    )


if __name__ == "__main__":
    main()
