"""``phbench sweep CONFIG``: run every run of a sweep file, resuming finished ones.

``--dry-run`` lists the runs (run id and swept values) without running them; with
``--estimate`` it also times a few steps of each shape of run and prints the calibrated
time per run, in all, and at ``--workers`` (``phbench.sweep.estimate``). Runs execute
in this process (``--workers 1``), in a local pool of processes (default: one per core)
or on Dask (``--executor dask`` for a local cluster, ``--scheduler tcp://HOST:PORT`` to
join one). ``--shards N`` splits every JAX optimizer step of a run over N CPU cores (for a
single long run with ``--workers 1``; ``PHBENCH_JAX_SHARDS``). Exit status 1 when a run
failed or was lost (a diverged run is a result), or when a table could not be written (a
full disk: the sweep stops, see ``run_sweep``).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from phbench.backend import SHARDS_ENV
from phbench.cli.validate import add_results_option
from phbench.errors import PhbenchError
from phbench.sweep.config import load_config

if TYPE_CHECKING:
    from phbench.sweep.spec import RunSpec


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("sweep", help="run a sweep config (resumes finished runs)")
    parser.add_argument("config", type=Path, help="sweep config (YAML)")
    add_results_option(parser)
    parser.add_argument("--dry-run", action="store_true", help="list the runs, run nothing")
    parser.add_argument(
        "--estimate",
        action="store_true",
        help="with --dry-run: time a few steps of each shape of run (the runs without their "
        "seed) and print the calibrated time of the sweep",
    )
    parser.add_argument("--executor", choices=("local", "dask"), default="local")
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="worker processes (default: number of cores; 1 runs in this process)",
    )
    parser.add_argument("--scheduler", metavar="ADDRESS", help="join this Dask scheduler")
    parser.add_argument(
        "--shards",
        type=int,
        default=None,
        metavar="N",
        help="split each JAX optimizer step's batch over N CPU cores (use with --workers 1)",
    )
    rerun = parser.add_mutually_exclusive_group()
    rerun.add_argument(
        "--retry-failed", action="store_true", help="run failed runs again (default: keep them)"
    )
    rerun.add_argument("--force", action="store_true", help="run every run again")
    parser.add_argument(
        "--reuse",
        type=Path,
        action="append",
        default=[],
        metavar="ROOT",
        help="copy the runs this sweep lacks from finished, verified copies in results "
        "folders under ROOT (same run id: same spec and code versions) instead of computing "
        "them (repeatable)",
    )
    parser.set_defaults(run=run)


def _dry_run(args: argparse.Namespace) -> int:
    from phbench.sweep.expand import expand

    config = load_config(args.config)
    folder = config.output_folder(str(args.config), args.results)
    runs = expand(config, str(args.config))
    for run in runs:
        values = " ".join(f"{key}={value}" for key, value in run.swept.items())
        print(f"{run.run_id}  {values}")
    print(f"{len(runs)} runs -> {folder}")
    if args.estimate:
        return _estimate(runs, folder, args.workers)
    return 0


def _estimate(runs: list[RunSpec], folder: Path, workers: int) -> int:
    from phbench.sweep.estimate import calibrate_shapes, schedule, shapes
    from phbench.sweep.store import Store

    finished = Store(folder).finished() if folder.is_dir() else {}
    todo = [run for run in runs if run.run_id not in finished]
    grouped = shapes(todo)
    print(f"calibrating {len(grouped)} shapes of the {len(todo)} runs to do", file=sys.stderr)
    durations: list[float] = []
    failed = 0
    for calibration in calibrate_shapes(grouped.values(), one_thread=workers > 1):
        values, shape, process = calibration.label, calibration.shape, calibration.process
        peak = "" if process.peak_mb is None else f", peak {process.peak_mb:.0f} MiB"
        if shape is None:
            failed += 1
            print(
                f"{values}: calibration process {process.death()} after "
                f"{process.seconds:.0f} s{peak}"
            )
            continue
        if shape.status == "failed":
            failed += 1
            print(f"{values}: calibration run failed: {shape.message}")
            continue
        durations += calibration.durations
        print(
            f"{values}: {shape.runs} runs x {shape.per_run_s / 60:.1f} min "
            f"(calibration {shape.calibration_s:.1f} s, {len(shape.loops)} loops{peak})"
        )
    if durations:
        wall = schedule(durations, workers)
        print(
            f"{len(durations)} runs: {sum(durations) / 3600:.2f} h of run time, longest run "
            f"{max(durations) / 60:.1f} min; at {workers} workers about {wall / 3600:.2f} h "
            f"(longest first; workers assumed not to slow each other)"
        )
    return 1 if failed else 0


def run(args: argparse.Namespace) -> int:
    if args.estimate and not args.dry_run:
        raise PhbenchError("--estimate goes with --dry-run (it times the runs, runs nothing)")
    if args.dry_run:
        return _dry_run(args)
    from phbench.results import summary
    from phbench.sweep.executors import make_executor
    from phbench.sweep.runner import run_sweep

    config = load_config(args.config)
    if args.shards is not None:
        if args.shards < 1:
            raise PhbenchError(f"--shards must be at least 1, got {args.shards}")
        os.environ[SHARDS_ENV] = str(args.shards)  # read by each run's backend
    executor = make_executor(args.executor, args.workers, args.scheduler)
    rerun = "all" if args.force else "failed" if args.retry_failed else "none"
    report = run_sweep(config, str(args.config), executor, args.results, rerun, reuse=args.reuse)
    print(summary(report.folder))
    troubled = report.counts["failed"] + report.counts["lost"]
    if report.counts["lost"]:
        print(f"{report.counts['lost']} runs lost; rerun the sweep to resume", file=sys.stderr)
    if report.counts["elsewhere"]:
        print(
            f"{report.counts['elsewhere']} runs left to another sweep of this folder that "
            "holds them",
            file=sys.stderr,
        )
    if report.stopped:
        print(f"error: {report.stopped}; the sweep stopped, rerun it to resume", file=sys.stderr)
    return 1 if troubled else 0
