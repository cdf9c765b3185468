"""Parameter sweeps: runs per minute, compiles and memory of a sweep over plant parameters
(``sweep_config``, with per-run and with shared programs, on one worker in this process),
and plant-episodes per second of ``--plants`` sampled plants in one call against ``--alone``
of them one call each (benchmarks/README.md, "Parameter sweeps").
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from benchmarks.harness import (
    Timestamped,
    benchmark_parser,
    jax_event_seconds,
    rss_mb,
    start,
    time_call,
    timed_sweep,
)
from phbench import programs
from phbench.backend import time_grid
from phbench.core import PortHamiltonian
from phbench.registry import default_registry
from phbench.simulate import constant_input_rollout, sample_initial_states
from phbench.sweep.executors import limit_threads, make_executor

BENCHMARK = "parameter-sweep"
COLUMNS = (
    "case", "runs", "total_s", "steady_runs_per_min", "compiles", "rss_20_mb", "peak_rss_mb",
    "rss_growth", "plant_episodes_per_s", "speedup",
)  # fmt: skip
RSS_AFTER = 20


def sweep_config(runs: int) -> dict[str, object]:
    """``runs`` simulate runs of the planar pendulum (jax float64, batch 4, 0.2 s at dt
    0.01) that differ only in mass ~ U(0.1, 2) kg and the input u ~ U(-1, 1)."""
    uniform = {"distribution": "uniform"}
    params = {
        "base.system.parameters.mass": uniform | {"low": 0.1, "high": 2.0},
        "base.options.u": uniform | {"low": -1.0, "high": 1.0},
    }
    return {
        "name": "parameter-sweep", "experiment": {"kind": "simulate"},
        "base": {"system": {"name": "planar"}, "task": "swingup",
                 "backend": {"name": "jax", "dtype": "float64"},
                 "options": {"batch": 4, "horizon": 0.2, "dt": 0.01}},
        "sweep": {"random": {"n": runs, "seed": 0, "params": params}},
    }  # fmt: skip


def measure_sweep(runs: int, clear_programs: bool, compiles: list[float]) -> dict[str, Any]:
    """A fresh sweep of ``runs`` runs: runs per minute after the first, XLA compiles during it
    (``compiles``: the seconds of every compilation so far), resident MiB after the 20th run
    and the most after any later one, and their ratio."""
    programs.clear()
    resident: list[float] = []

    def after_each() -> None:
        resident.append(rss_mb(os.getpid()))
        if clear_programs:
            programs.clear()

    executor = Timestamped(make_executor("local", 1, None), after_each)
    before = len(compiles)
    sweep = timed_sweep(sweep_config(runs), executor)
    if sweep.counts.get("ok", 0) != runs:
        raise RuntimeError(f"the sweep did not finish: {sweep.counts}")
    times = executor.finished_at
    at_20 = resident[min(RSS_AFTER, runs) - 1]
    peak = max(resident[min(RSS_AFTER, runs) - 1 :])
    return {
        "case": "per-run programs" if clear_programs else "shared programs", "runs": runs,
        "total_s": sweep.seconds,
        "steady_runs_per_min": 60 * (runs - 1) / (times[-1] - times[0]),
        "compiles": len(compiles) - before, "rss_20_mb": at_20, "peak_rss_mb": peak,
        "rss_growth": peak / at_20, "plant_episodes_per_s": "", "speedup": "",
    }  # fmt: skip


def measure_plant_batch(plants: int, alone: int) -> list[dict[str, Any]]:
    """Plant-episodes per second: ``plants`` sampled plants in one call, and ``alone`` of
    them one call each (the same compiled program)."""
    registry = default_registry()
    backend = registry.backend("jax", dtype="float64")
    system = registry.system("planar")
    rng = np.random.default_rng(0)
    draws = [type(system).sample_parameters(rng) for _ in range(plants)]
    task = system.task("swingup")
    ts = time_grid(2.0, 0.01)

    def prepared(draw_set: Sequence[dict[str, float]]) -> Callable[[], Any]:
        """The rollout of these plants from their own initial states, compiled."""
        ph = PortHamiltonian(programs.plant_batch(system, draw_set, backend), backend)
        z0 = sample_initial_states(ph, task, len(draw_set), 1)
        u = backend.asarray(np.full((len(draw_set), system.m), 0.5))
        rollout = constant_input_rollout(ph, ts)

        def call() -> Any:
            return rollout(z0, u).block_until_ready()

        call()  # compile (once per batch size)
        return call

    together = plants / time_call(prepared(draws))
    calls = [prepared([draw]) for draw in draws[:alone]]
    one_by_one = alone / sum(time_call(call) for call in calls)
    empty = dict.fromkeys(COLUMNS, "")
    return [
        empty | {"case": f"{plants} plants, one call", "runs": plants,
                 "plant_episodes_per_s": together, "speedup": together / one_by_one},
        empty | {"case": "one plant per call", "runs": alone,
                 "plant_episodes_per_s": one_by_one, "speedup": 1.0},
    ]  # fmt: skip


def parser() -> argparse.ArgumentParser:
    """The benchmark's arguments (``benchmarks.harness.benchmark_parser`` and its own)."""
    parser = benchmark_parser("benchmarks.parameter_sweep")
    parser.add_argument("--runs", type=int, default=400, help="runs of the shared-programs sweep")
    parser.add_argument("--before-runs", type=int, default=40, help="runs of the per-run sweep")
    parser.add_argument("--plants", type=int, default=1000)
    parser.add_argument("--alone", type=int, default=50, help="plants timed one call each")
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    run = start(parser(), argv)
    args = run.args
    limit_threads()
    compiles = jax_event_seconds()["compile"]
    before = measure_sweep(args.before_runs, True, compiles)
    after = measure_sweep(args.runs, False, compiles)
    after["speedup"] = after["steady_runs_per_min"] / before["steady_runs_per_min"]
    before["speedup"] = 1.0
    rows = [before, after, *measure_plant_batch(args.plants, args.alone)]
    run.write(
        BENCHMARK, "Parameter sweeps", rows, COLUMNS,
        "the sweeps: simulate runs over mass ~ U(0.1, 2) kg and u ~ U(-1, 1) (planar, jax "
        "float64, batch 4, 0.2 s at dt 0.01, one worker in this process); speedup: steady "
        "runs per minute against per-run programs, measured in this run. The plant batch: "
        "planar plants drawn from U(0, 2), 2 s at dt 0.01 under u = 0.5; speedup against one "
        "plant per call.",
    )  # fmt: skip


if __name__ == "__main__":
    main()
