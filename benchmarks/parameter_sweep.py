"""Parameter sweeps: runs per minute, compiles and memory of a sweep over plant parameters,
and plant-episodes per second of a batch of sampled plants in one call.

**The sweep** is ``--runs`` tiny ``simulate`` runs that differ only in their plant's mass
and input (``random`` block: mass ~ U(0.1, 2) kg, u ~ U(-1, 1)), on the planar pendulum,
JAX float64, a batch of 4 initial states, 0.2 s at dt = 0.01, ``--workers 1`` (in this
process), each a fresh sweep into an empty folder. It runs in two modes, in the same
process and machine state:

- ``per-run programs``: the shared programs are cleared after every run
  (``phbench.programs.clear``), so each run traces and compiles its own rollout, as every
  run did when parameter values were constants of the compiled program;
- ``shared programs``: the default, where runs of one shape share one compiled program
  with the parameter values traced (``phbench.programs.plant_program``).

Columns: ``steady_runs_per_min`` over the runs after the first (the first includes the one
compile both modes pay), ``compiles`` (XLA compilations during the sweep, counted by
``jax.monitoring``), ``rss_20_mb`` (resident memory of this process after the 20th run)
and ``peak_rss_mb`` (the largest after any later run), with their ratio ``rss_growth``.

**The plant batch** is ``--plants`` planar pendulums with mass, length and gain drawn from
the system's U(0, 2) (``phbench.programs.plant_batch``), each with its own initial swing-up
state, rolled out for 2 s at dt = 0.01 (rk4) under u = 0.5: once as one call on the batch,
and plant by plant on ``--alone`` of them (one compiled program for all, so only the calls
differ). ``plant_episodes_per_s`` is plants over seconds (after a first, compiling call).

    python -m benchmarks.parameter_sweep [--runs 400] [--before-runs 40] [--plants 1000]
        [--alone 50] [--out DIR]
"""

from __future__ import annotations

import argparse
import io
import resource
import shlex
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import Timestamped, provenance, time_call, write_results
from phbench import programs
from phbench.backend import time_grid
from phbench.core import PortHamiltonian
from phbench.registry import default_registry
from phbench.simulate import constant_input_rollout, sample_initial_states
from phbench.sweep.config import parse_config
from phbench.sweep.executors import limit_threads, make_executor
from phbench.sweep.runner import run_sweep

BENCHMARK = "parameter-sweep"
COLUMNS = (
    "case",
    "runs",
    "total_s",
    "steady_runs_per_min",
    "compiles",
    "rss_20_mb",
    "peak_rss_mb",
    "rss_growth",
    "plant_episodes_per_s",
    "speedup",
)
COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"
RSS_AFTER = 20


class CompileCounter:
    """Counts XLA compilations from the moment it is made (a ``jax.monitoring`` listener)."""

    def __init__(self) -> None:
        import jax

        self.count = 0
        jax.monitoring.register_event_duration_secs_listener(self._heard)

    def _heard(self, event: str, duration: float, **kwargs: Any) -> None:
        if event == COMPILE_EVENT:
            self.count += 1


def resident_mb() -> float:
    """This process's resident memory now (VmRSS), MiB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def sweep_config(runs: int) -> dict[str, object]:
    """``runs`` simulate runs over random plant masses and inputs (planar, jax float64)."""
    return {
        "name": "parameter-sweep",
        "experiment": {"kind": "simulate"},
        "base": {
            "system": {"name": "planar"},
            "task": "swingup",
            "backend": {"name": "jax", "dtype": "float64"},
            "options": {"batch": 4, "horizon": 0.2, "dt": 0.01},
        },
        "sweep": {
            "random": {
                "n": runs,
                "seed": 0,
                "params": {
                    "base.system.parameters.mass": {
                        "distribution": "uniform",
                        "low": 0.1,
                        "high": 2.0,
                    },
                    "base.options.u": {"distribution": "uniform", "low": -1.0, "high": 1.0},
                },
            }
        },
    }


def measure_sweep(runs: int, clear_programs: bool, compiles: CompileCounter) -> dict[str, Any]:
    """One fresh sweep of ``runs`` runs in this process (see the module docstring)."""
    programs.clear()
    config = parse_config(sweep_config(runs), "parameter-sweep.yaml")
    resident: list[float] = []

    def after_each() -> None:
        resident.append(resident_mb())
        if clear_programs:
            programs.clear()

    executor = Timestamped(make_executor("local", 1, None), after_each)
    before = compiles.count
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        report = run_sweep(
            config, "parameter-sweep.yaml", executor, Path(folder), stream=io.StringIO()
        )
        total = time.perf_counter() - start
    if report.counts.get("ok", 0) != runs:
        raise RuntimeError(f"the sweep did not finish: {report.counts}")
    times = executor.finished_at
    at_20 = resident[min(RSS_AFTER, runs) - 1]
    peak = max(resident[min(RSS_AFTER, runs) - 1 :])
    return {
        "case": "per-run programs" if clear_programs else "shared programs",
        "runs": runs,
        "total_s": total,
        "steady_runs_per_min": 60 * (runs - 1) / (times[-1] - times[0]),
        "compiles": compiles.count - before,
        "rss_20_mb": at_20,
        "peak_rss_mb": peak,
        "rss_growth": peak / at_20,
        "plant_episodes_per_s": "",
        "speedup": "",
    }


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
    row = dict.fromkeys(COLUMNS, "")
    return [
        row
        | {
            "case": f"{plants} plants, one call",
            "runs": plants,
            "plant_episodes_per_s": together,
            "speedup": together / one_by_one,
        },
        row
        | {
            "case": "one plant per call",
            "runs": alone,
            "plant_episodes_per_s": one_by_one,
            "speedup": 1.0,
        },
    ]


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.parameter_sweep")
    parser.add_argument("--runs", type=int, default=400, help="runs of the shared-programs sweep")
    parser.add_argument("--before-runs", type=int, default=40, help="runs of the per-run sweep")
    parser.add_argument("--plants", type=int, default=1000)
    parser.add_argument("--alone", type=int, default=50, help="plants timed one call each")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    limit_threads()
    machine = provenance()
    compiles = CompileCounter()
    before = measure_sweep(args.before_runs, True, compiles)
    after = measure_sweep(args.runs, False, compiles)
    after["speedup"] = after["steady_runs_per_min"] / before["steady_runs_per_min"]
    before["speedup"] = 1.0
    rows = [before, after, *measure_plant_batch(args.plants, args.alone)]
    notes = (
        f"- command: `python -m benchmarks.parameter_sweep {shlex.join(arguments)}`\n"
        "- the sweeps: simulate runs over mass ~ U(0.1, 2) kg and u ~ U(-1, 1) (planar, jax "
        "float64, batch 4, 0.2 s at dt 0.01, one worker in this process); speedup: steady "
        "runs per minute against per-run programs, measured in this run. The plant batch: "
        "planar plants drawn from U(0, 2), 2 s at dt 0.01 under u = 0.5; speedup against one "
        "plant per call."
    )
    print(write_results(args.out, BENCHMARK, machine, rows, COLUMNS, "Parameter sweeps", notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
