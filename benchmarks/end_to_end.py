"""End to end: one full torsional co-learning run, its wall time and peak memory.

One ``colearn`` run of the torsional swing-up with ``oes`` on jax float32, as a user runs
it (``phbench sweep`` of a one-run config, in this process, into a temporary folder):
Phase 0 (step-excited data, the warm-up model fit), K = 3 outer iterations of theta-step
and phi-step, then the evaluation on the true plant (200 test states, 5 s) and the stability
certificate. The settings are the loop's defaults (``phbench.experiments.colearn.
ColearnOptions``): the seed's solver steps (rk4, 0.01 s for the model data, 0.02 s for the
policy), 0.15 s step-excited trajectories, T = 3 s, eta 1e-2; a NeuralPH of 2 x 64 tanh
layers per network and 200 policy steps of batch 64 per phi-step (``--model-hidden``,
``--model-layers``, ``--batch``, ``--iters``, ``--rounds``, ``--warmup-states``,
``--test`` and ``--backend`` change them). Every JAX optimizer step is split over
``--shards`` CPU cores (default 2, as ``phbench sweep --shards 2 --workers 1``).

Recorded: the wall time of the sweep (start to stored run), the phase times of the run
(``iterations.seconds``), and the peak resident memory of this process
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``; run the benchmark in its own process, as
``python -m benchmarks.suite`` does, so that nothing else counts).

Usage::

    python -m benchmarks.end_to_end [--model-hidden 64] [--model-layers 2] [--batch 64]
        [--iters 200] [--shards 2] [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import io
import os
import shlex
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.common import peak_rss_mb, provenance, write_results
from phbench.backend import SHARDS_ENV
from phbench.sweep.config import parse_config
from phbench.sweep.executors import make_executor
from phbench.sweep.runner import run_sweep
from phbench.sweep.store import Store

BENCHMARK = "end-to-end"
COLUMNS = (
    "system",
    "controller",
    "backend",
    "shards",
    "dtype",
    "batch",
    "model_hidden",
    "model_layers",
    "policy_steps",
    "status",
    "warmup_s",
    "phases_s",
    "wall_s",
    "peak_rss_mb",
    "success_rate",
)


def colearn_config(args: argparse.Namespace) -> dict[str, Any]:
    """The one-run sweep config of the benchmark."""
    return {
        "name": "end-to-end",
        "experiment": {"kind": "colearn"},
        "base": {
            "system": {"name": "torsional"},
            "task": "swingup",
            "backend": {"name": args.backend, "dtype": "float32"},
            "options": {
                "controller": "oes",
                "eta": 0.01,
                "model_hidden": args.model_hidden,
                "model_layers": args.model_layers,
                "batch": args.batch,
                "iters": args.iters,
                "rounds": args.rounds,
                "warmup_states": args.warmup_states,
                "test": args.test,
            },
        },
        "sweep": {"seeds": [0]},
    }


def run(args: argparse.Namespace) -> dict[str, Any]:
    config = parse_config(colearn_config(args), "e2e.yaml")
    os.environ[SHARDS_ENV] = str(args.shards)  # as ``phbench sweep --shards`` does
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        report = run_sweep(
            config, "e2e.yaml", make_executor("local", 1), Path(folder), stream=io.StringIO()
        )
        wall = time.perf_counter() - start
        tables = Store(report.folder).load()
    iterations, runs = tables["iterations"], tables["runs"]
    status = ",".join(f"{key} {value}" for key, value in sorted(report.counts.items()))
    warmup = iterations.loc[iterations["phase"] == "warmup", "seconds"]
    return {
        "system": "torsional",
        "controller": "oes",
        "backend": args.backend,
        "shards": args.shards,
        "dtype": "float32",
        "batch": args.batch,
        "rounds": args.rounds,
        "model_hidden": args.model_hidden,
        "model_layers": args.model_layers,
        "policy_steps": args.iters,
        "status": status,
        "warmup_s": float(warmup.iloc[0]) if len(warmup) else float("nan"),
        "phases_s": float(iterations["seconds"].max()),
        "wall_s": wall,
        "median_s": wall,
        "repeats": 1,
        "peak_rss_mb": peak_rss_mb(),
        "success_rate": float(runs["metric.success_rate"].iloc[0]),
    }


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.end_to_end")
    parser.add_argument("--model-hidden", type=int, default=64)
    parser.add_argument("--model-layers", type=int, default=2)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--iters", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--warmup-states", type=int, default=64)
    parser.add_argument("--test", type=int, default=200)
    parser.add_argument("--backend", default="jax")
    parser.add_argument("--shards", type=int, default=2, help="jax: cores per optimizer step")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    machine = provenance()
    row = run(args)
    notes = (
        f"- command: `python -m benchmarks.end_to_end {shlex.join(arguments)}`\n"
        "- one colearn run (torsional swing-up, oes, jax float32, warm-up + K = 3 iterations, "
        "evaluation and certificate), in-process; wall_s: the whole sweep; warmup_s and "
        "phases_s: the run's cumulative phase times; peak_rss_mb: peak resident memory of "
        "the process."
    )
    print(write_results(args.out, BENCHMARK, machine, [row], COLUMNS, "End to end", notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
