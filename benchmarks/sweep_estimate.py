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

then ``total`` (the run time of the whole sweep) and ``wall at W workers`` (the runs handed
out longest first, workers assumed not to slow each other: at most one worker per core).

    python -m benchmarks.sweep_estimate configs/swingup.yaml --workers 2 [--label swingup]
"""

from __future__ import annotations

import argparse
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from benchmarks.common import peak_rss_mb, provenance, write_results
from phbench.sweep.config import load_config
from phbench.sweep.estimate import ShapeEstimate, calibrate, schedule, shapes
from phbench.sweep.executors import limit_threads
from phbench.sweep.expand import expand
from phbench.sweep.progress import swept_text
from phbench.sweep.spec import RunSpec

BENCHMARK = "sweep-estimate"
COLUMNS = ("shape", "runs", "status", "loops", "loops_s", "rest_s", "per_run_s", "peak_rss_mb")


def calibrated(run: RunSpec, runs: int, one_thread: bool) -> tuple[ShapeEstimate, float]:
    """``calibrate(run, runs)`` and this process's peak memory after it (MiB); with
    ``one_thread`` under the pool workers' one-thread limits."""
    if one_thread:
        limit_threads()
    return calibrate(run, runs), peak_rss_mb()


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
    args = parser.parse_args(argv)
    machine = provenance()
    runs = expand(load_config(args.config), str(args.config))
    rows: list[dict[str, Any]] = []
    durations: list[float] = []
    spawn = multiprocessing.get_context("spawn")
    for members in shapes(runs).values():
        with ProcessPoolExecutor(1, mp_context=spawn) as child:
            job = child.submit(calibrated, members[0], len(members), args.workers > 1)
            shape, peak_mb = job.result()
        rows.append(shape_row(shape, peak_mb))
        print(rows[-1], flush=True)
        if shape.status != "failed":
            durations += [shape.per_run_s] * shape.runs
    wall = schedule(durations, args.workers) if durations else 0.0
    blank = {"status": "", "loops": "", "loops_s": "", "rest_s": "", "peak_rss_mb": ""}
    for label, seconds in (("total", sum(durations)), (f"wall at {args.workers} workers", wall)):
        rows.append(
            {"shape": label, "runs": len(durations), **blank, "per_run_s": round(seconds, 1)}
        )
    notes = (
        f"`{args.config}`: {len(runs)} runs in {len(rows) - 2} shapes, each shape calibrated "
        "once in a fresh process (one thread per library when --workers > 1, as a pool worker), "
        "on this machine as loaded at the start (load_1m above). Failed calibrations count "
        "in no total."
    )
    name = BENCHMARK + (f"-{args.label}" if args.label else "")
    print(write_results(args.out, name, machine, rows, COLUMNS, "A sweep's calibrated time", notes))


if __name__ == "__main__":
    main()
