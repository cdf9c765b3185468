"""Where one run's time goes, by phase: its calibrated training loops and its compilations.

The selected run is calibrated in this process (``phbench.sweep.estimate.calibrate``) on
``--shards`` JAX shards while a JAX listener sums XLA's compile and trace seconds. Rows: each
training loop in the run's order (``steps`` N, ``per_step_s`` s after its first step,
``full_s`` = N x s), then ``compile`` and ``trace`` (event count, total s), ``calibration``
(W, the calibration's wall time) and ``estimate`` (W + the loops' skipped steps).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from benchmarks.harness import benchmark_parser, jax_event_seconds, run_named, selected_run, start
from phbench.backend import SHARDS_ENV
from phbench.sweep.estimate import calibrate

NAME = "run-phases"


def phase(loop: str, full_s: float, steps: int | str = "", per_step_s: float | str = "") -> dict:
    """One row of the table (see the module)."""
    return {"loop": loop, "steps": steps, "per_step_s": per_step_s, "full_s": round(full_s, 1)}


def main(argv: Sequence[str] | None = None) -> None:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0], run=True)
    parser.add_argument("--shards", type=int, default=1)
    invocation = start(parser, argv)
    args = invocation.args
    os.environ[SHARDS_ENV] = str(args.shards)
    totals = jax_event_seconds()
    run = selected_run(args.config, args.where)
    estimate = calibrate(run, 1)
    rows = [
        phase(str(index), loop.total * loop.per_step_s, loop.total, round(loop.per_step_s, 4))
        for index, loop in enumerate(estimate.loops, start=1)
    ]
    rows += [phase(name, sum(seconds), len(seconds)) for name, seconds in totals.items()]
    rows += [phase("calibration", estimate.calibration_s), phase("estimate", estimate.per_run_s)]
    invocation.write(
        NAME, "Where one run's time goes, by phase", rows, list(rows[0]),
        f"{run_named(args.config, args.where, run)}, shards {args.shards}: calibration status "
        f"{estimate.status}",
        "compile and trace: every JAX compilation and trace of the calibration run (the full "
        "run compiles the same programs)",
    )  # fmt: skip


if __name__ == "__main__":
    main()
