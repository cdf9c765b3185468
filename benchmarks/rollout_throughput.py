"""Rollout throughput of every plant on every backend, in state-steps per second.

Timed: one call of the compiled constant-input rollout (``phbench.simulate.
constant_input_rollout``, rk4) over steps = horizon / dt from the ``regulation`` task's
initial states under zero input; throughput = batch x steps / median_s (a state-step
advances one z in R^{2n} by one rk4 step). JAX's first call is ``compile_s``; torch runs
under ``torch.no_grad()`` (benchmarks/README.md, "Rollout throughput").
"""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from benchmarks.harness import (
    benchmark_parser,
    library_cases,
    start,
    time_call,
    time_repeats,
    use_torch_threads,
)
from phbench import Backend, PortHamiltonian, default_registry
from phbench.backend import DTYPES, time_grid
from phbench.simulate import constant_input_rollout, sample_initial_states

BENCHMARK = "rollout"
METHOD = "rk4"
TASK = "regulation"
COLUMNS = (
    "system", "backend", "torch_threads", "dtype", "batch", "repeats", "median_s", "min_s", "max_s",
    "state_steps_per_s", "compile_s",
)  # fmt: skip


def measure_case(
    ph: PortHamiltonian, ts: np.ndarray, batch: int, args: argparse.Namespace
) -> dict[str, Any]:
    """The row of one (backend, system, batch): seconds per rollout call over the grid
    ``ts``, state-steps per second, and (JAX) the first call's seconds."""
    backend: Backend = ph.backend
    rollout = constant_input_rollout(ph, ts, METHOD)
    z0 = sample_initial_states(ph, ph.system.task(TASK), batch, args.seed)
    u = backend.asarray(np.zeros((batch, ph.m)))

    def call() -> None:
        result = rollout(z0, u)
        if hasattr(result, "block_until_ready"):  # JAX dispatches asynchronously
            result.block_until_ready()

    torch_side = backend.library == "torch"
    with torch.no_grad() if torch_side else contextlib.nullcontext():
        first_s = time_call(call)
        timing = time_repeats(call, args.repeats, args.budget_s)
    steps = len(ts) - 1
    return {
        "torch_threads": torch.get_num_threads() if torch_side else "",
        "backend": backend.name, "device": backend.device, "dtype": backend.dtype,
        "system": ph.system.name, "method": METHOD, "dt": args.dt, "batch": batch,
        "steps": steps, "repeats": timing.repeats, "median_s": timing.median,
        "min_s": timing.minimum, "max_s": timing.maximum,
        "state_steps_per_s": batch * steps / timing.median,
        "compile_s": first_s if backend.library == "jax" else "",
    }  # fmt: skip


def measure(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every (backend, dtype, torch threads, system, batch) case's row."""
    registry = default_registry()
    ts = time_grid(args.horizon, args.dt)
    rows = []
    for backend_name in args.backends:
        for dtype in args.dtypes:
            backend = registry.backend(backend_name, dtype=dtype)
            for _, threads in library_cases(backend.library, [1], args.threads):
                use_torch_threads(threads)
                for system in args.systems:
                    ph = PortHamiltonian(registry.system(system), backend)
                    for batch in args.batches:
                        rows.append(row := measure_case(ph, ts, batch, args))
                        print(
                            f"{backend_name:>5} {dtype} {system:>9} batch {batch:>5}: "
                            f"{row['state_steps_per_s']:.3g} state-steps/s", flush=True
                        )  # fmt: skip
    return rows


def parser() -> argparse.ArgumentParser:
    """The benchmark's arguments (``benchmarks.harness.benchmark_parser`` and its own)."""
    registry = default_registry()
    parser = benchmark_parser("benchmarks.rollout_throughput", __doc__.splitlines()[0], threads=[1])
    parser.add_argument("--batches", type=int, nargs="+", default=[256, 4096])
    parser.add_argument("--repeats", type=int, default=5, help="timed calls per case")
    parser.add_argument(
        "--budget-s", type=float, default=30.0,
        help="seconds per case after which no further repeats start (at least 3 run)",
    )  # fmt: skip
    parser.add_argument("--systems", nargs="+", default=registry.names("system"))
    parser.add_argument("--backends", nargs="+", default=registry.names("backend"))
    parser.add_argument("--dtypes", nargs="+", choices=DTYPES, default=list(DTYPES))
    parser.add_argument("--horizon", type=float, default=1.0, help="rollout length [s]")
    parser.add_argument("--dt", type=float, default=0.01, help="rk4 step [s]")
    parser.add_argument("--seed", type=int, default=0, help="seed of the initial states")
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    run = start(parser(), argv)
    args = run.args
    counts = {"--repeats": [args.repeats], "--batches": args.batches, "--threads": args.threads}
    for key, values in counts.items():
        if bad := [value for value in values if value < 1]:
            raise SystemExit(f"error: {key} {bad[0]}: must be positive")
    rows = measure(args)
    run.write(
        BENCHMARK, "Rollout throughput", rows, COLUMNS,
        f"fixed-step {METHOD}, dt = {args.dt} s, {rows[0]['steps']} steps, zero input, "
        f"initial states from the `{TASK}` task; throughput = batch x steps / median seconds "
        "per rollout call. torch: `torch.no_grad()` on `torch_threads` intra-op thread(s); "
        "JAX: timed after a warm-up call whose wall time (trace + compile + one run) is "
        "`compile_s`, results blocked with `block_until_ready()`.",
    )  # fmt: skip


if __name__ == "__main__":
    main()
