"""A whole sweep's calibrated time, shape by shape: ``phbench sweep --dry-run --estimate``
recorded, with each shape's training loops.

Every shape of ``CONFIG`` (its runs without their seed, ``phbench.sweep.estimate.shapes``)
is calibrated once, as the estimate does (each training loop cut to its first step plus a
few timed ones, everything else run whole), each in a fresh process of its own so that its
peak memory is its own. One row per shape:

- ``shape``: its swept values; ``runs``: the sweep's runs of that shape; ``status``: the
  calibration run's;
- ``loops``: each training loop in the run's order as ``steps x seconds per step`` (a model
  fit's epochs, a policy optimization's steps; the first step, which compiles, left out);
- ``loops_s``: the loops' time in a full run (sum of steps x per step), ``rest_s``: the rest
  (data collection, evaluations, compilations, the loops' first steps), ``per_run_s`` =
  loops_s + rest_s, the estimated full run; ``peak_rss_mb``: the peak resident memory of
  the calibration's process (MiB), what one worker of that shape needs;
- a calibration whose process dies (killed by the kernel's out-of-memory killer or another
  signal, or exiting on an error; ``phbench.sweep.estimate.calibrate_apart``) is a row too:
  ``status`` ``killed (signal N)`` or ``died (exit N)``, ``loops`` how long it ran,
  ``peak_rss_mb`` the process's peak as last read from ``/proc`` (every second), no estimate;

then ``total`` (the run time of the whole sweep) and ``wall at W workers`` (the runs handed
out longest first, workers assumed not to slow each other: at most one worker per core) over
the shapes calibrated ``ok`` or ``diverged``. ``--where COLUMN=VALUE ...`` calibrates only
the shapes whose swept values match (as in ``benchmarks.run_profile``). The record is
written again after every shape (its notes say how many of them are in), so a stopped
benchmark keeps the shapes it calibrated.

    python -m benchmarks.sweep_estimate configs/swingup.yaml --workers 2 [--label swingup]
        [--where name=jax]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from benchmarks.common import provenance, write_results
from benchmarks.run_profile import matches
from phbench.progress import swept_text
from phbench.sweep.config import load_config
from phbench.sweep.estimate import Apart, ShapeEstimate, calibrate_apart, schedule, shapes
from phbench.sweep.expand import expand
from phbench.sweep.spec import RunSpec

BENCHMARK = "sweep-estimate"
COLUMNS = ("shape", "runs", "status", "loops", "loops_s", "rest_s", "per_run_s", "peak_rss_mb")


def killed_row(run: RunSpec, runs: int, process: Apart) -> dict[str, Any]:
    """The row of a shape whose calibration process died before it was done."""
    exitcode = process.exitcode
    return {
        "shape": swept_text(run).rsplit(" seed=", 1)[0],
        "runs": runs,
        "status": f"killed (signal {-exitcode})" if exitcode < 0 else f"died (exit {exitcode})",
        "loops": f"died after {process.seconds:.0f} s",
        "loops_s": "",
        "rest_s": "",
        "per_run_s": "",
        "peak_rss_mb": "" if process.peak_mb is None else round(process.peak_mb),
    }


def shape_row(shape: ShapeEstimate, peak_mb: float) -> dict[str, Any]:
    """The row of one calibrated shape (see the module)."""
    loops_s = sum(loop.total * loop.per_step_s for loop in shape.loops)
    return {
        "shape": swept_text(shape.run).rsplit(" seed=", 1)[0],
        "runs": shape.runs,
        "status": shape.status,
        "loops": " ".join(f"{loop.total}x{loop.per_step_s:.3g}" for loop in shape.loops),
        "loops_s": round(loops_s, 1),
        "rest_s": round(shape.per_run_s - loops_s, 1),
        "per_run_s": round(shape.per_run_s, 1),
        "peak_rss_mb": round(peak_mb),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--workers", type=int, default=1, help="workers of the wall figure")
    parser.add_argument("--label", default="", help="text added to the result file names")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--where", nargs="*", default=[], metavar="COLUMN=VALUE")
    args = parser.parse_args(argv)
    where = dict(item.split("=", 1) for item in args.where)
    machine = provenance()
    runs = expand(load_config(args.config), str(args.config))
    rows: list[dict[str, Any]] = []
    durations: list[float] = []
    selected = [members for members in shapes(runs).values() if matches(members[0], where)]
    if not selected:
        raise SystemExit(f"--where selects no shape of {args.config}")
    notes = (
        f"`{args.config}`: {len(runs)} runs in {len(shapes(runs))} shapes"
        + (f", {len(selected)} of them selected by --where {' '.join(args.where)}" if where else "")
        + "; each shape calibrated once in a fresh process (one thread per library when "
        "--workers > 1, as a pool worker), on this machine as loaded at the start (load_1m "
        "above). Failed and killed calibrations count in no total."
    )
    name = BENCHMARK + (f"-{args.label}" if args.label else "")
    for done, members in enumerate(selected, start=1):
        shape, process = calibrate_apart(members[0], len(members), args.workers > 1)
        if shape is None:
            rows.append(killed_row(members[0], len(members), process))
        else:
            rows.append(shape_row(shape, process.peak_mb or 0.0))
            if shape.status != "failed":
                durations += [shape.per_run_s] * shape.runs
        print(rows[-1], flush=True)
        so_far = (
            ""
            if done == len(selected)
            else f" Shapes calibrated so far: {done} of {len(selected)}."
        )
        table = rows + total_rows(durations, args.workers)
        path = write_results(
            args.out, name, machine, table, COLUMNS, "A sweep's calibrated time", notes + so_far
        )
    print(path)


def total_rows(durations: list[float], workers: int) -> list[dict[str, Any]]:
    """The rows ``total`` (the runs' estimated time) and ``wall at W workers``."""
    wall = schedule(durations, workers) if durations else 0.0
    blank = {"status": "", "loops": "", "loops_s": "", "rest_s": "", "peak_rss_mb": ""}
    return [
        {"shape": label, "runs": len(durations), **blank, "per_run_s": round(seconds, 1)}
        for label, seconds in (("total", sum(durations)), (f"wall at {workers} workers", wall))
    ]


if __name__ == "__main__":
    main()
