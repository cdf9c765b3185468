"""A whole sweep's calibrated time, shape by shape: ``phbench sweep --dry-run --estimate``
recorded, with each shape's training loops.

Each shape of ``CONFIG`` (its runs without their seed) that the ``--where`` items match is
calibrated in a fresh process (``phbench.sweep.estimate.calibrate_shapes``). Its row:
``runs``, ``status``, ``loops`` (each training loop as N x s: its full step count, its mean
seconds per step after the first), ``loops_s`` = sum N x s, ``rest_s``, ``per_run_s`` =
loops_s + rest_s and ``peak_rss_mb`` (MiB); a process that died has its signal or exit code
in ``status``. Then ``total`` (the runs' seconds) and ``wall at W workers`` (longest run
first) over the shapes calibrated ``ok`` or ``diverged``. The record is written again after
every shape.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from benchmarks.harness import benchmark_parser, run_matches, start, where_values
from phbench.sweep.config import load_config
from phbench.sweep.estimate import Calibration, calibrate_shapes, schedule, shapes
from phbench.sweep.expand import expand

NAME = "sweep-estimate"
BLANK = dict.fromkeys(("status", "loops", "loops_s", "rest_s", "per_run_s", "peak_rss_mb"), "")


def shape_row(calibration: Calibration) -> dict[str, Any]:
    """The row of one calibrated shape, or of one whose process died (see the module)."""
    shape, process = calibration.shape, calibration.process
    row = {"shape": calibration.label, "runs": calibration.runs, **BLANK}
    peak = "" if process.peak_mb is None else round(process.peak_mb)
    if shape is None:
        code = process.exitcode
        status = f"killed (signal {-code})" if code < 0 else f"died (exit {code})"
        loops = f"died after {process.seconds:.0f} s"
        return row | {"status": status, "loops": loops, "peak_rss_mb": peak}
    loops_s = sum(loop.total * loop.per_step_s for loop in shape.loops)
    return row | {
        "status": shape.status,
        "loops": " ".join(f"{loop.total}x{loop.per_step_s:.3g}" for loop in shape.loops),
        "loops_s": round(loops_s, 1),
        "rest_s": round(shape.per_run_s - loops_s, 1),
        "per_run_s": round(shape.per_run_s, 1),
        "peak_rss_mb": peak or 0,
    }


def total_rows(durations: list[float], workers: int) -> list[dict[str, Any]]:
    """The rows ``total`` (the runs' estimated seconds) and ``wall at W workers``."""
    wall = schedule(durations, workers) if durations else 0.0
    return [
        {"shape": label, "runs": len(durations), **BLANK, "per_run_s": round(seconds, 1)}
        for label, seconds in (("total", sum(durations)), (f"wall at {workers} workers", wall))
    ]


def main(argv: Sequence[str] | None = None) -> None:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0], run=True)
    parser.add_argument("--workers", type=int, default=1, help="workers of the wall figure")
    invocation = start(parser, argv)
    args = invocation.args
    wanted = where_values(args.where)
    runs = expand(load_config(args.config), str(args.config))
    groups = [members for members in shapes(runs).values() if run_matches(members[0], wanted)]
    if not groups:
        raise SystemExit(f"error: --where {' '.join(args.where)} selects no shape of {args.config}")
    selected = f", {len(groups)} of them selected by --where {' '.join(args.where)}"
    about = (
        f"`{args.config}`: {len(runs)} runs in {len(shapes(runs))} shapes"
        f"{selected if wanted else ''}; each shape calibrated once in a fresh process (one "
        "thread per library when --workers > 1, as a pool worker); failed and killed "
        "calibrations count in no total"
    )
    rows: list[dict[str, Any]] = []
    durations: list[float] = []
    for done, calibration in enumerate(calibrate_shapes(groups, args.workers > 1), start=1):
        rows.append(shape_row(calibration))
        durations += calibration.durations
        so_far = (
            [] if done == len(groups) else [f"shapes calibrated so far: {done} of {len(groups)}"]
        )
        table = rows + total_rows(durations, args.workers)
        invocation.write(NAME, "A sweep's calibrated time", table, list(rows[0]), about, *so_far)


if __name__ == "__main__":
    main()
