"""Sweep throughput: finished runs per minute on small runs, with 1 and with 2 workers.

Each measurement is a fresh sweep of ``small_sweep`` (1 worker: in this process; N: a pool
of N spawned processes; one thread each); ``--repeats`` rounds take every worker count in
turn, the speedups against the first count of the same round; ``machine_scaling`` is the
machine's own ceiling, N processes of one pure-Python loop side by side.
"""

from __future__ import annotations

import argparse
import multiprocessing
import statistics
import time
from collections.abc import Sequence
from typing import Any

from benchmarks.harness import Timestamped, benchmark_parser, start, timed_sweep
from phbench.sweep.executors import limit_threads, make_executor

BENCHMARK = "sweep-throughput"
COLUMNS = (
    "repeat", "workers", "runs", "total_s", "startup_s", "median_s", "steady_runs_per_min",
    "run_wall_s", "steady_speedup", "total_speedup", "machine_scaling",
)  # fmt: skip


def small_sweep(runs: int, horizon: float) -> dict[str, object]:
    """A sweep config of ``runs`` small simulate runs, one per seed: the planar pendulum on
    torch float64, a batch of 4 initial states, ``horizon`` s at dt 0.01."""
    return {
        "name": "throughput", "experiment": {"kind": "simulate"},
        "base": {"system": {"name": "planar"}, "backend": {"name": "torch", "dtype": "float64"},
                 "options": {"batch": 4, "horizon": horizon, "dt": 0.01}},
        "sweep": {"seeds": list(range(runs))},
    }  # fmt: skip


def measure(runs: int, horizon: float, workers: int) -> dict[str, Any]:
    """A fresh sweep on ``workers`` workers: seconds to its end and to the N-th finished run,
    runs per minute after the first N (median_s = 60 / that), the runs' median wall time."""
    executor = Timestamped(make_executor("local", workers, None))
    sweep = timed_sweep(small_sweep(runs, horizon), executor, ["runs"])
    if sweep.counts.get("ok", 0) != runs or runs <= workers:
        raise RuntimeError(f"sweep with {workers} workers did not finish: {sweep.counts}")
    times, total = executor.finished_at, sweep.seconds
    steady_rate = 60 * (runs - workers) / (times[-1] - times[workers - 1])
    return {
        "workers": workers, "runs": runs, "horizon_s": horizon, "total_s": total,
        "startup_s": times[workers - 1] - sweep.started, "median_s": 60 / steady_rate,
        "repeats": runs - workers, "steady_runs_per_min": steady_rate,
        "total_runs_per_min": 60 * runs / total,
        "run_wall_s": float(sweep.tables["runs"]["wall_time_s"].median()),
    }  # fmt: skip


def spin(iterations: int) -> float:
    """Seconds of a pure-Python loop of ``iterations`` multiply-adds (one core's work)."""
    start_s = time.perf_counter()
    total = 0
    for i in range(iterations):
        total += i * i
    return time.perf_counter() - start_s


def machine_scaling(workers: int, iterations: int, repeats: int = 3) -> float:
    """``workers`` x (time of one loop alone) / (mean time of ``workers`` loops side by
    side), each the best of ``repeats``: the ceiling of any N-worker speedup here (1 for
    one worker)."""
    if workers == 1:
        return 1.0
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        pool.map(spin, [1000] * workers)  # start the processes first
        alone = min(pool.apply(spin, (iterations,)) for _ in range(repeats))
        together = min(
            statistics.mean(pool.map(spin, [iterations] * workers, chunksize=1))
            for _ in range(repeats)
        )
    return workers * alone / together


def speedup_summary(rows: Sequence[dict[str, Any]], workers: Sequence[int]) -> list[str]:
    """A line per worker count after the first: the median steady speedup over the rounds,
    its range and the median machine ceiling."""
    lines = []
    for count in workers[1:]:
        mine = [row for row in rows if row["workers"] == count]
        speedups = [row["steady_speedup"] for row in mine]
        ceiling = statistics.median(row["machine_scaling"] for row in mine)
        lines.append(
            f"{count} workers: median steady speedup {statistics.median(speedups):.3g} over "
            f"{len(speedups)} round(s) (range {min(speedups):.3g}-{max(speedups):.3g}); "
            f"median machine ceiling {ceiling:.3g}"
        )
    return lines


def parser() -> argparse.ArgumentParser:
    """The benchmark's arguments (``benchmarks.harness.benchmark_parser`` and its own)."""
    parser = benchmark_parser("benchmarks.sweep_throughput")
    parser.add_argument("--runs", type=int, default=24)
    parser.add_argument("--horizon", type=float, default=10.0)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=4, help="rounds over the worker counts")
    parser.add_argument("--spin", type=int, default=20_000_000, help="machine_scaling loop")
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    run = start(parser(), argv)
    args = run.args
    limit_threads()  # one thread in this process too: 1 worker = 1 core, as in the pool
    rows = []
    for repeat in range(args.repeats):
        measured = [measure(args.runs, args.horizon, workers) for workers in args.workers]
        first = measured[0]
        for row in measured:
            row["repeat"] = repeat
            row["steady_speedup"] = row["steady_runs_per_min"] / first["steady_runs_per_min"]
            row["total_speedup"] = row["total_runs_per_min"] / first["total_runs_per_min"]
            row["machine_scaling"] = machine_scaling(row["workers"], args.spin)
        rows += measured
    run.write(
        BENCHMARK, "Sweep throughput", rows, COLUMNS,
        f"{args.runs} simulate runs (planar, torch float64, batch 4, {args.horizon} s at "
        "dt 0.01); 1 worker: in this process, N > 1: a spawned pool, one thread each. "
        "startup_s: until the N-th run; median_s: steady seconds per run (60 / "
        "steady_runs_per_min); speedups against the first row of the same round.",
        *speedup_summary(rows, args.workers),
    )  # fmt: skip


if __name__ == "__main__":
    main()
