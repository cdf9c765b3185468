"""Sweep throughput: finished runs per minute on small runs, with 1 and with 2 workers.

The sweep is ``RUNS`` small ``simulate`` runs (planar pendulum on torch, a batch of 4
initial states, ``--horizon`` s (default 10) at dt = 0.01, one run per seed).
``--workers 1`` runs them in this process; ``N > 1`` in a pool of N spawned processes;
every worker, this process included, runs torch, BLAS and XLA on one thread
(``phbench.sweep.executors.limit_threads``), so N workers use N cores. Each measurement is
a fresh sweep into an empty folder, timed from the start of the sweep; the time at which
each run's result reaches the sweep is recorded.

- ``total_s``: start to the last stored run, the pool's start-up included;
- ``startup_s``: start to the N-th finished run (each worker has then imported torch and
  done its first run, whose warm-up this includes);
- ``steady_runs_per_min``: the runs after the first N over the time they took, the
  sweep's throughput once its workers are up; ``median_s`` = 60 / that rate;
- ``run_wall_s``: the median of the runs' own wall times (``runs.wall_time_s``, measured in
  the worker), which shows whether N workers slow each other down.

The ratios of the rates to those of the first worker count in the same round (``--repeats``
rounds, each over every worker count in turn, so that the machine's drift hits all alike)
are the scaling (``steady_speedup``, ``total_speedup``); the notes give each worker count's
median steady speedup over the rounds and its range (this machine drifts from minute to
minute, so one round alone says little). ``machine_scaling`` is the
ceiling the machine itself allows, measured in the same run: N processes running the same
pure-Python loop side by side against one alone (N x time alone / time side by side; 2 on
two independent cores, less where the cores share more than they say).

    python -m benchmarks.sweep_throughput [--runs 24] [--horizon 10] [--workers 1 2] [--out DIR]
"""

from __future__ import annotations

import argparse
import io
import multiprocessing
import shlex
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.common import Timestamped, provenance, write_results
from phbench.sweep.config import parse_config
from phbench.sweep.executors import limit_threads, make_executor
from phbench.sweep.runner import run_sweep
from phbench.sweep.store import Store

BENCHMARK = "sweep-throughput"
COLUMNS = (
    "repeat",
    "workers",
    "runs",
    "total_s",
    "startup_s",
    "median_s",
    "steady_runs_per_min",
    "run_wall_s",
    "steady_speedup",
    "total_speedup",
    "machine_scaling",
)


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


def measure(runs: int, horizon: float, workers: int) -> dict[str, Any]:
    """Total, start-up and steady-state figures of a fresh sweep with ``workers`` workers."""
    config = parse_config(small_sweep(runs, horizon), "throughput.yaml")
    executor = Timestamped(make_executor("local", workers, None))
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        report = run_sweep(config, "throughput.yaml", executor, Path(folder), stream=io.StringIO())
        total = time.perf_counter() - start
        run_walls = Store(report.folder).load()["runs"]["wall_time_s"]
    if report.counts.get("ok", 0) != runs or runs <= workers:
        raise RuntimeError(f"sweep with {workers} workers did not finish: {report.counts}")
    times = executor.finished_at
    steady_rate = 60 * (runs - workers) / (times[-1] - times[workers - 1])
    return {
        "workers": workers,
        "runs": runs,
        "horizon_s": horizon,
        "total_s": total,
        "startup_s": times[workers - 1] - start,
        "median_s": 60 / steady_rate,
        "repeats": runs - workers,
        "steady_runs_per_min": steady_rate,
        "total_runs_per_min": 60 * runs / total,
        "run_wall_s": float(run_walls.median()),
    }


def spin(iterations: int) -> float:
    """Seconds of a pure-Python loop of ``iterations`` multiply-adds (one core's work)."""
    start = time.perf_counter()
    total = 0
    for i in range(iterations):
        total += i * i
    return time.perf_counter() - start


def machine_scaling(workers: int, iterations: int, repeats: int = 3) -> float:
    """How much faster ``workers`` processes finish ``workers`` equal CPU-bound loops than
    one process finishes one: ``workers`` x (time alone) / (mean time side by side), each
    the best of ``repeats``. The ceiling of any N-worker speedup on this machine, measured
    in the same run (1 for one worker)."""
    if workers == 1:
        return 1.0
    context = multiprocessing.get_context("spawn")
    with context.Pool(workers) as pool:
        pool.map(spin, [1000] * workers)  # start the processes first
        alone = min(pool.apply(spin, (iterations,)) for _ in range(repeats))
        together = min(
            statistics.mean(pool.map(spin, [iterations] * workers, chunksize=1))
            for _ in range(repeats)
        )
    return workers * alone / together


def speedup_summary(rows: Sequence[dict[str, Any]], workers: Sequence[int]) -> str:
    """One line per worker count after the first: the median steady speedup over the
    rounds, its range and the median machine ceiling."""
    lines = []
    for count in workers[1:]:
        mine = [row for row in rows if row["workers"] == count]
        speedups = [row["steady_speedup"] for row in mine]
        ceiling = statistics.median(row["machine_scaling"] for row in mine)
        lines.append(
            f"- {count} workers: median steady speedup {statistics.median(speedups):.3g} over "
            f"{len(speedups)} round(s) (range {min(speedups):.3g}-{max(speedups):.3g}); "
            f"median machine ceiling {ceiling:.3g}"
        )
    return "\n".join(lines)


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.sweep_throughput")
    parser.add_argument("--runs", type=int, default=24)
    parser.add_argument("--horizon", type=float, default=10.0)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=4, help="rounds over the worker counts")
    parser.add_argument("--spin", type=int, default=20_000_000, help="machine_scaling loop")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    limit_threads()  # one thread in this process too: 1 worker = 1 core, as in the pool
    machine = provenance()
    rows = []
    for repeat in range(args.repeats):  # the worker counts alternate: drift hits them alike
        measured = [measure(args.runs, args.horizon, workers) for workers in args.workers]
        for row in measured:
            row["repeat"] = repeat
            row["steady_speedup"] = row["steady_runs_per_min"] / measured[0]["steady_runs_per_min"]
            row["total_speedup"] = row["total_runs_per_min"] / measured[0]["total_runs_per_min"]
            row["machine_scaling"] = machine_scaling(row["workers"], args.spin)
        rows += measured
    notes = (
        f"- command: `python -m benchmarks.sweep_throughput {shlex.join(arguments)}`\n"
        f"- {args.runs} simulate runs (planar, torch float64, batch 4, {args.horizon} s at "
        "dt 0.01); 1 worker: in this process, N > 1: a spawned pool, one thread each. "
        "startup_s: until the N-th run; median_s: steady seconds per run (60 / "
        "steady_runs_per_min); speedups against the first row of the same round.\n"
        + speedup_summary(rows, args.workers)
    )
    print(write_results(args.out, BENCHMARK, machine, rows, COLUMNS, "Sweep throughput", notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
