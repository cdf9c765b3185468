"""A third party's controller scored on the standard suite, timed step by step.

The steps of docs/leaderboard.md ("Scoring a new controller"), each a new process as a user
types it, from an empty working folder ``--work``:

1. ``phbench new-plugin NAME --kind controller --dir WORK``: the package skeleton;
2. ``pip install --no-deps --no-build-isolation --target WORK/site WORK/phbench-NAME``;
3. ``phbench leaderboard --controller NAME --suite SUITE --archive ARCHIVE
   --results WORK/results --workers N`` with ``WORK/site`` on ``PYTHONPATH``: the
   controller's runs of every suite task, then the board beside the archived baselines.

One row per step (its seconds and exit status), then one row per run the leaderboard step
computed (task, paradigm, seed, status and the run's own wall time, ``wall_time_s`` of its
runs table). Only the new controller's runs are computed: the baselines' come from the
archive, and the record says if any other run was made.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from benchmarks.harness import benchmark_parser, phbench_command, start
from phbench.sweep.store import MARKER

NAME = "new-controller-suite"
COLUMNS = ["step", "task", "paradigm", "controller", "seed", "status", "seconds"]


def timed_step(step: str, command: list[str], env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``command`` to its end: the record's row of the step (``status`` its exit status,
    no task, paradigm, controller or seed); its output is passed through to this process's."""
    began = time.perf_counter()
    done = subprocess.run(command, env=env, check=False)
    seconds = time.perf_counter() - began
    row = dict.fromkeys(COLUMNS, "")
    return row | {"step": step, "status": done.returncode, "seconds": round(seconds, 2)}


def computed_runs(results: Path) -> list[dict[str, Any]]:
    """One row per finished run under ``results/*/TASK`` (a suite's task folders)."""
    rows = []
    for marker in sorted(results.glob(f"*/*/runs/*/{MARKER}")):
        table = pd.read_parquet(marker.parent / "runs.parquet").iloc[0]
        rows.append({
            "step": "run",
            "task": marker.parents[2].name,
            "paradigm": table["experiment.options.paradigm"],
            "controller": table["experiment.options.controller"],
            "seed": int(table["seed"]),
            "status": table["status"],
            "seconds": round(float(table["wall_time_s"]), 2),
        })  # fmt: skip
    return rows


def score_new_controller(
    name: str, work: Path, suite: Path, archive: Path, workers: int
) -> list[dict[str, Any]]:
    """The three steps of the module in ``work`` (which must not exist yet): their rows,
    then the computed runs' rows; a step that fails ends the walk."""
    work.mkdir(parents=True)
    site, results = work / "site", work / "results"
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation"]
    python_path = os.pathsep.join(filter(None, [str(site), os.environ.get("PYTHONPATH", "")]))
    board = ["leaderboard", "--controller", name, "--suite", str(suite)]
    board += ["--archive", str(archive), "--results", str(results), "--workers", str(workers)]
    skeleton = ["new-plugin", name, "--kind", "controller", "--dir", str(work)]
    steps = [
        ("new-plugin", phbench_command(*skeleton), None),
        ("pip install", [*pip, "--target", str(site), str(work / f"phbench-{name}")], None),
        ("leaderboard", phbench_command(*board), os.environ | {"PYTHONPATH": python_path}),
    ]
    rows = []
    for step, command, env in steps:
        rows.append(timed_step(step, command, env))
        if rows[-1]["status"] != 0:
            break
    return rows + computed_runs(results)


def main(argv: Sequence[str] | None = None) -> None:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0])
    parser.add_argument("--name", default="my_controller", help="the new controller's name")
    parser.add_argument("--work", type=Path, required=True, help="a new, empty working folder")
    parser.add_argument("--suite", type=Path, default=Path("configs/suite/v1"))
    parser.add_argument("--archive", type=Path, default=Path("evidence"))
    parser.add_argument("--workers", type=int, default=2)
    invocation = start(parser, argv)
    args = invocation.args
    if args.work.exists():
        raise SystemExit(f"error: --work {str(args.work)!r}: already exists (give a new folder)")
    rows = score_new_controller(args.name, args.work, args.suite, args.archive, args.workers)
    others = sorted({row["controller"] for row in rows if row["step"] == "run"} - {args.name})
    invocation.write(
        NAME, "A new controller scored on the standard suite", rows, COLUMNS,
        f"suite `{args.suite}`, baselines from `{args.archive}`, {args.workers} workers",
        "rows `run`: the runs the leaderboard step computed, each its own wall time; the "
        "leaderboard step's seconds hold them all (and the board's bootstrap)",
        f"runs of other controllers computed: {', '.join(others) or 'none'}",
    )  # fmt: skip
    if any(row["status"] != 0 for row in rows if row["step"] != "run"):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
