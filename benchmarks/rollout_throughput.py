"""Rollout throughput of every plant on every backend, in state-steps per second.

What is measured: the wall-clock time of one call of the compiled constant-input rollout
``phbench.simulate.constant_input_rollout`` (fixed-step ``rk4``, Kutta's 3/8 rule, four
evaluations of the pH vector field per step) over ``steps = horizon / dt`` steps, for a
batch of initial states drawn from the plant's ``regulation`` task, under zero input.
Throughput is ``batch * steps / median_s`` state-steps per second: one state-step advances
one state z in R^{2n} by one rk4 step.

- JAX: the first call per batch shape traces and compiles the whole rollout (``jax.jit``);
  its wall time (trace + XLA compile + one execution) is the column ``compile_s``. Timed
  calls end with ``block_until_ready()``. XLA keeps its default CPU thread pool.
- torch: the rollout runs under ``torch.no_grad()`` (an inference rollout; the gradient of
  H inside the vector field is taken without keeping a graph). One untimed warm-up call
  precedes the timed ones; ``compile_s`` is empty as nothing is compiled. The intra-op
  thread count is ``--threads`` (default 1) and is recorded as ``torch_threads``.

Each case is timed ``--repeats`` times (fewer, but at least 3, once ``--budget-s`` seconds
are spent on it) and reports the median, minimum and maximum seconds per call.

Usage::

    python -m benchmarks.rollout_throughput [--batches 256 4096] [--repeats 5]
        [--systems planar torsional two_link] [--backends torch jax]
        [--dtypes float32 float64] [--threads 1] [--out benchmarks/results]

writes ``<out>/rollout-<YYYY-MM-DD>-<host>.csv`` and a ``.md`` table beside it.
"""

from __future__ import annotations

import argparse
import contextlib
import shlex
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.common import (
    Timing,
    machine_summary,
    markdown_table,
    provenance,
    result_stem,
    time_call,
    time_repeats,
    write_csv,
    write_markdown,
)
from phbench import Backend, PortHamiltonian, default_registry
from phbench.backend import DTYPES, time_grid
from phbench.simulate import constant_input_rollout, sample_initial_states

BENCHMARK = "rollout"
METHOD = "rk4"
TASK = "regulation"
#: One CSV row: column name -> value (seconds, state-steps per second, provenance text).
Row = dict[str, Any]
RESULTS = Path(__file__).resolve().parent / "results"

#: The measurement columns that follow the provenance columns in every CSV row.
MEASUREMENT_COLUMNS: tuple[str, ...] = (
    "torch_threads",
    "backend",
    "device",
    "dtype",
    "system",
    "method",
    "dt",
    "batch",
    "steps",
    "repeats",
    "median_s",
    "min_s",
    "max_s",
    "state_steps_per_s",
    "compile_s",
)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    registry = default_registry()
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.rollout_throughput",
        description="Rollout throughput (state-steps/s) of each plant on each backend.",
    )
    parser.add_argument("--batches", type=int, nargs="+", default=[256, 4096])
    parser.add_argument("--repeats", type=int, default=5, help="timed calls per case")
    parser.add_argument(
        "--budget-s",
        type=float,
        default=30.0,
        help="seconds per case after which no further repeats start (at least 3 run)",
    )
    parser.add_argument("--systems", nargs="+", default=registry.names("system"))
    parser.add_argument("--backends", nargs="+", default=registry.names("backend"))
    parser.add_argument("--dtypes", nargs="+", choices=DTYPES, default=list(DTYPES))
    parser.add_argument("--horizon", type=float, default=1.0, help="rollout length [s]")
    parser.add_argument("--dt", type=float, default=0.01, help="rk4 step [s]")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--seed", type=int, default=0, help="seed of the initial states")
    parser.add_argument("--out", type=Path, default=RESULTS, help="output folder")
    args = parser.parse_args(argv)
    if args.repeats < 1 or min(args.batches) < 1 or args.threads < 1:
        parser.error("--repeats, --batches and --threads must be positive")
    return args


def block(result: Any) -> None:
    """Wait for an asynchronously dispatched result (JAX); torch on CPU is synchronous."""
    ready = getattr(result, "block_until_ready", None)
    if ready is not None:
        ready()


def inference_context(backend: Backend) -> contextlib.AbstractContextManager[Any]:
    """``torch.no_grad()`` for the torch backend, nothing for the others."""
    return torch.no_grad() if backend.library == "torch" else contextlib.nullcontext()


def measure_case(
    backend: Backend,
    rollout: Callable[[Any, Any], Any],
    ph: PortHamiltonian,
    batch: int,
    args: argparse.Namespace,
) -> tuple[Timing, float]:
    """(timing of the rollout calls, seconds of the first call) for one batch size."""
    task = ph.system.task(TASK)
    z0 = sample_initial_states(ph, task, batch, args.seed)
    u = backend.asarray(np.zeros((batch, ph.m)))

    def call() -> None:
        block(rollout(z0, u))

    with inference_context(backend):
        first_s = time_call(call)
        timing = time_repeats(call, args.repeats, args.budget_s)
    return timing, first_s


def result_row(
    machine: dict[str, str],
    backend: Backend,
    system: str,
    batch: int,
    steps: int,
    timing: Timing,
    first_s: float,
    args: argparse.Namespace,
) -> Row:
    """One CSV row: provenance, then ``MEASUREMENT_COLUMNS`` (seconds, state-steps/s)."""
    compiles = backend.library == "jax"
    measurement: Row = {
        "torch_threads": torch.get_num_threads(),
        "backend": backend.name,
        "device": backend.device,
        "dtype": backend.dtype,
        "system": system,
        "method": METHOD,
        "dt": args.dt,
        "batch": batch,
        "steps": steps,
        "repeats": timing.repeats,
        "median_s": timing.median,
        "min_s": timing.minimum,
        "max_s": timing.maximum,
        "state_steps_per_s": batch * steps / timing.median,
        "compile_s": first_s if compiles else None,
    }
    return machine | measurement


def run(args: argparse.Namespace) -> list[Row]:
    """Measure every (backend, dtype, system, batch) case; return the CSV rows."""
    registry = default_registry()
    machine = provenance()
    ts = time_grid(args.horizon, args.dt)
    steps = len(ts) - 1
    rows = []
    for backend_name in args.backends:
        for dtype in args.dtypes:
            backend = registry.backend(backend_name, dtype=dtype)
            for system_name in args.systems:
                ph = PortHamiltonian(registry.system(system_name), backend)
                rollout = constant_input_rollout(ph, ts, METHOD)
                for batch in args.batches:
                    timing, first_s = measure_case(backend, rollout, ph, batch, args)
                    row = result_row(
                        machine, backend, system_name, batch, steps, timing, first_s, args
                    )
                    print(progress_line(row), flush=True)
                    rows.append(row)
    return rows


def progress_line(row: Row) -> str:
    return (
        f"{row['backend']:>5} {row['dtype']} {row['system']:>9} batch {row['batch']:>5}: "
        f"median {row['median_s'] * 1e3:9.3f} ms over {row['repeats']} repeats, "
        f"{row['state_steps_per_s']:.3g} state-steps/s"
    )


def table_row(row: Row) -> list[str]:
    """A Markdown row: times in ms, throughput in millions of state-steps per second."""

    def ms(key: str) -> str:
        return f"{row[key] * 1e3:.3g}"

    compile_s = row["compile_s"]
    return [
        str(row["system"]),
        str(row["backend"]),
        str(row["dtype"]),
        str(row["batch"]),
        str(row["repeats"]),
        ms("median_s"),
        f"{ms('min_s')} – {ms('max_s')}",
        f"{row['state_steps_per_s'] / 1e6:.3g}",
        "–" if compile_s is None else f"{compile_s:.2f}",
    ]


TABLE_HEADER = (
    "system",
    "backend",
    "dtype",
    "batch",
    "repeats",
    "median [ms]",
    "min – max [ms]",
    "throughput [M state-steps/s]",
    "compile [s]",
)


def markdown_sections(rows: list[Row], command: str) -> list[str]:
    """Machine, command, what was measured, and the results table."""
    first = rows[0]
    machine = {key: str(value) for key, value in first.items()}
    ordered = sorted(rows, key=lambda r: (r["system"], r["backend"], r["dtype"], r["batch"]))
    setup = (
        f"Fixed-step {first['method']}, dt = {first['dt']} s, {first['steps']} steps, zero "
        f"input, initial states from the `{TASK}` task. Throughput = batch x steps / median "
        f"seconds per rollout call. torch: `torch.no_grad()`, {first['torch_threads']} "
        "intra-op thread(s); JAX: timed after a warm-up call whose wall time (trace + compile "
        "+ one run) is `compile [s]`, results blocked with `block_until_ready()`."
    )
    return [
        machine_summary(machine),
        f"Command: `{command}`",
        setup,
        markdown_table(TABLE_HEADER, [table_row(row) for row in ordered]),
    ]


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    rows = run(args)
    machine = rows[0]
    stem = result_stem(BENCHMARK, str(machine["date"]), str(machine["host"]))
    csv_path = args.out / f"{stem}.csv"
    write_csv(csv_path, rows)
    given = sys.argv[1:] if argv is None else list(argv)
    command = shlex.join(["python", "-m", "benchmarks.rollout_throughput", *given])
    write_markdown(
        csv_path.with_suffix(".md"), "Rollout throughput", markdown_sections(rows, command)
    )
    print(f"wrote {csv_path} and {csv_path.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
