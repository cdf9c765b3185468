"""Sweep throughput: finished runs per minute on small runs, with 1 and with 2 workers.

The sweep is ``RUNS`` small ``simulate`` runs (planar pendulum on torch, a batch of 4
initial states, ``--horizon`` s (default 10) at dt = 0.01, one run per seed).
``--workers 1`` runs them in this process; ``N > 1`` in a pool of N spawned processes,
one thread each. Each measurement is a fresh sweep into an empty folder, timed from the
start of the sweep to its last stored run, so the pool's start-up (each worker imports
torch) is included. The ratio of the two rates, measured in one run of this script, is the
scaling from 1 to N workers.

    python -m benchmarks.sweep_throughput [--runs 24] [--horizon 10] [--workers 1 2] [--out DIR]
"""

from __future__ import annotations

import argparse
import io
import tempfile
import time
from pathlib import Path

from benchmarks.common import (
    machine_summary,
    markdown_table,
    provenance,
    result_stem,
    write_csv,
    write_markdown,
)
from phbench.sweep.config import parse_config
from phbench.sweep.executors import make_executor
from phbench.sweep.runner import run_sweep


def small_sweep(runs: int, horizon: float) -> dict[str, object]:
    """A sweep config of ``runs`` small simulate runs (one per seed)."""
    return {
        "name": "throughput",
        "experiment": {"kind": "simulate"},
        "base": {
            "system": {"name": "planar"},
            "backend": {"name": "torch", "dtype": "float64"},
            "options": {"batch": 4, "horizon": horizon, "dt": 0.01},
        },
        "sweep": {"seeds": list(range(runs))},
    }


def measure(runs: int, horizon: float, workers: int) -> float:
    """Seconds for a fresh sweep of ``runs`` small runs with ``workers`` workers."""
    config = parse_config(small_sweep(runs, horizon), "throughput.yaml")
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        report = run_sweep(
            config,
            "throughput.yaml",
            make_executor("local", workers, None),
            Path(folder),
            stream=io.StringIO(),
        )
        seconds = time.perf_counter() - start
    if report.counts.get("ok", 0) != runs:
        raise RuntimeError(f"sweep with {workers} workers did not finish: {report.counts}")
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=24)
    parser.add_argument("--horizon", type=float, default=10.0)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = parser.parse_args()

    machine = provenance()
    rows = []
    for workers in args.workers:
        seconds = measure(args.runs, args.horizon, workers)
        rows.append(
            machine
            | {
                "workers": workers,
                "runs": args.runs,
                "horizon_s": args.horizon,
                "seconds": f"{seconds:.2f}",
                "runs_per_minute": f"{60 * args.runs / seconds:.1f}",
            }
        )
        print(f"{workers} workers: {args.runs} runs in {seconds:.1f} s")
    base = float(rows[0]["runs_per_minute"])
    for row in rows:
        row["speedup"] = f"{float(row['runs_per_minute']) / base:.2f}"
    stem = result_stem("sweep-throughput", machine["date"], machine["host"])
    write_csv(args.out / f"{stem}.csv", rows)
    table = markdown_table(
        ["workers", "runs", "seconds", "runs per minute", "speedup vs first"],
        [
            [str(r["workers"]), str(r["runs"]), r["seconds"], r["runs_per_minute"], r["speedup"]]
            for r in rows
        ],
    )
    command = "python -m benchmarks.sweep_throughput " + " ".join(
        ["--runs", str(args.runs), "--horizon", str(args.horizon), "--workers"]
        + [str(workers) for workers in args.workers]
    )
    write_markdown(
        args.out / f"{stem}.md",
        "Sweep throughput",
        [machine_summary(machine), f"Command: `{command}`", table],
    )


if __name__ == "__main__":
    main()
