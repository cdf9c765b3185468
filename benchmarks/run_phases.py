"""Where one run's time goes, by phase: its calibrated training loops and its compilations.

The run is the one of ``CONFIG`` whose swept values match every ``--where COLUMN=VALUE``
(as in ``benchmarks.run_profile``). It is calibrated as ``phbench sweep --dry-run
--estimate`` does (``phbench.sweep.estimate.calibrate``: every training loop cut to its
first step plus a few timed ones, everything else run whole), in this process, while a
JAX event listener sums the seconds XLA spent compiling (``backend_compile`` events) and
tracing (``jaxpr_trace`` events). One row per training loop, in the run's order:

- ``loop``: its place in the run; ``steps``: its full step count (a model fit's epochs or a
  policy optimization's steps), ``per_step_s``: its mean time per step after the first;
  ``full_s`` = steps x per_step_s, the loop's time in the full run without its first step;

then the rows ``compile`` and ``trace`` (count of events in ``steps``, their total seconds
in ``full_s``), ``calibration`` (W, the calibration run's wall time) and ``estimate`` (the
estimated full run, W + the loops' skipped steps). ``--shards`` sets the JAX backend's
``shards`` for the run (``PHBENCH_JAX_SHARDS``).

    python -m benchmarks.run_phases configs/paper/two_link-paradigms.yaml \\
        --where controller=oes paradigm=learned seed=0 --shards 1 [--out benchmarks/results]
"""

from __future__ import annotations

import os
from collections import defaultdict
from typing import Any

from benchmarks.common import provenance, write_results
from benchmarks.run_profile import run_arguments, select
from phbench.sweep.estimate import calibrate

BENCHMARK = "run-phases"
COLUMNS = ("loop", "steps", "per_step_s", "full_s")
#: JAX's duration events of a compilation and of a trace, by the end of their names
EVENTS = {"compile": "backend_compile_duration", "trace": "jaxpr_trace_duration"}


def compile_listener(totals: dict[str, list[float]]) -> Any:
    """A JAX duration listener that appends each compile and trace time to ``totals``."""

    def listen(event: str, duration: float, **_: Any) -> None:
        for name, suffix in EVENTS.items():
            if event.endswith(suffix):
                totals[name].append(duration)

    return listen


def main(argv: list[str] | None = None) -> None:
    parser = run_arguments(__doc__.splitlines()[0])
    parser.add_argument("--shards", type=int, default=1)
    args = parser.parse_args(argv)
    os.environ["PHBENCH_JAX_SHARDS"] = str(args.shards)
    import jax

    totals: dict[str, list[float]] = defaultdict(list)
    jax.monitoring.register_event_duration_secs_listener(compile_listener(totals))
    run = select(args.config, dict(item.split("=", 1) for item in args.where))
    machine = provenance()
    estimate = calibrate(run, 1)
    rows: list[dict[str, Any]] = [
        {
            "loop": str(index),
            "steps": loop.total,
            "per_step_s": round(loop.per_step_s, 4),
            "full_s": round(loop.total * loop.per_step_s, 1),
        }
        for index, loop in enumerate(estimate.loops, start=1)
    ]
    for name in EVENTS:
        rows.append(
            {
                "loop": name,
                "steps": len(totals[name]),
                "per_step_s": "",
                "full_s": round(sum(totals[name]), 1),
            }
        )
    rows.append(
        {
            "loop": "calibration",
            "steps": "",
            "per_step_s": "",
            "full_s": round(estimate.calibration_s, 1),
        }
    )
    rows.append(
        {"loop": "estimate", "steps": "", "per_step_s": "", "full_s": round(estimate.per_run_s, 1)}
    )
    notes = (
        f"Run {run.run_id} of `{args.config}` ({', '.join(args.where) or 'the only run'}), "
        f"shards {args.shards}: calibration status {estimate.status}, on this machine as "
        "loaded at the start (load_1m above). compile and trace: every JAX compilation and "
        "trace of the calibration run (the full run compiles the same programs)."
    )
    name = BENCHMARK + (f"-{args.label}" if args.label else "")
    print(
        write_results(
            args.out, name, machine, rows, COLUMNS, "Where one run's time goes, by phase", notes
        )
    )


if __name__ == "__main__":
    main()
