"""End to end: one full torsional co-learning run (``oes``, float32, the loop's defaults but
for the options given) as ``phbench sweep`` runs a one-run config, in this process: its wall
time and the process's peak resident memory (so run it in a process of its own).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from typing import Any

from benchmarks.harness import benchmark_parser, peak_rss_mb, start, timed_sweep
from phbench.backend import SHARDS_ENV
from phbench.sweep.executors import make_executor

BENCHMARK = "end-to-end"
COLUMNS = (
    "system", "controller", "backend", "shards", "dtype", "batch", "model_hidden", "model_layers",
    "policy_steps", "status", "warmup_s", "phases_s", "wall_s", "peak_rss_mb", "success_rate",
)  # fmt: skip
#: The colearn options the benchmark's arguments set, by argument name.
OPTIONS = ("model_hidden", "model_layers", "batch", "iters", "rounds", "warmup_states", "test")


def colearn_config(args: argparse.Namespace) -> dict[str, Any]:
    """The one-run sweep config of the benchmark."""
    options = {"controller": "oes", "eta": 0.01} | {key: getattr(args, key) for key in OPTIONS}
    return {
        "name": "end-to-end", "experiment": {"kind": "colearn"}, "sweep": {"seeds": [0]},
        "base": {"system": {"name": "torsional"}, "task": "swingup",
                 "backend": {"name": args.backend, "dtype": "float32"}, "options": options},
    }  # fmt: skip


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """The record's row: the sweep's wall time [s], the run's phase times [s], the process's
    peak RSS [MiB] and the run's success rate on its test states."""
    os.environ[SHARDS_ENV] = str(args.shards)  # as ``phbench sweep --shards`` does
    sweep = timed_sweep(colearn_config(args), make_executor("local", 1), ["iterations", "runs"])
    iterations, runs, wall = sweep.tables["iterations"], sweep.tables["runs"], sweep.seconds
    warmup = iterations.loc[iterations["phase"] == "warmup", "seconds"]
    status = ",".join(f"{key} {value}" for key, value in sorted(sweep.counts.items()))
    return {
        "system": "torsional", "controller": "oes", "backend": args.backend,
        "shards": args.shards, "dtype": "float32", "batch": args.batch, "rounds": args.rounds,
        "model_hidden": args.model_hidden, "model_layers": args.model_layers,
        "policy_steps": args.iters, "status": status,
        "warmup_s": float(warmup.iloc[0]) if len(warmup) else float("nan"),
        "phases_s": float(iterations["seconds"].max()), "wall_s": wall, "median_s": wall,
        "repeats": 1, "peak_rss_mb": peak_rss_mb(),
        "success_rate": float(runs["metric.success_rate"].iloc[0]),
    }  # fmt: skip


def parser() -> argparse.ArgumentParser:
    """The benchmark's arguments (``benchmarks.harness.benchmark_parser`` and its own)."""
    parser = benchmark_parser("benchmarks.end_to_end")
    defaults = (64, 2, 64, 200, 3, 64, 200)  # the colearn loop's own
    for key, default in zip(OPTIONS, defaults, strict=True):
        parser.add_argument(f"--{key.replace('_', '-')}", type=int, default=default)
    parser.add_argument("--backend", default="jax")
    parser.add_argument("--shards", type=int, default=2, help="jax: cores per optimizer step")
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    run = start(parser(), argv)
    run.write(
        BENCHMARK, "End to end", [measure(run.args)], COLUMNS,
        f"one colearn run (torsional swing-up, oes, {run.args.backend} float32, warm-up + "
        f"K = {run.args.rounds} iterations, evaluation and certificate), in-process; wall_s: "
        "the whole sweep; warmup_s and phases_s: the run's cumulative phase times; "
        "peak_rss_mb: peak resident memory of the process.",
    )  # fmt: skip


if __name__ == "__main__":
    main()
