"""Where one run of a sweep config spends its time: phbench's functions by cumulative time.

The run is the one of ``CONFIG`` whose swept values match every ``--where COLUMN=VALUE``
(the ``runs`` columns of ``phbench sweep --dry-run``, e.g. ``controller=oes
paradigm=learned seed=0``; short names match the last part of a column). It is computed
in this process (``phbench.sweep.worker.compute``: what a sweep's worker does, nothing
stored) under ``cProfile``. The table lists every function of ``phbench`` whose
cumulative time is at least ``--min-share`` of the run's wall time, by cumulative time:
``calls``, ``cumulative_s`` (the function and all it calls, compiled programs included),
``share`` of the run and ``own_s`` (time in its own Python lines). Nested rows overlap
(``train_policy`` is inside ``phi_step``); the shares do not add up to 1.

    python -m benchmarks.run_profile configs/paper/two_link-paradigms.yaml \\
        --where controller=oes paradigm=learned seed=0 [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time
from pathlib import Path
from typing import Any

from benchmarks.common import provenance, write_results
from phbench.sweep.config import load_config
from phbench.sweep.expand import expand
from phbench.sweep.spec import RunSpec
from phbench.sweep.worker import compute

BENCHMARK = "run-profile"
COLUMNS = ("function", "calls", "cumulative_s", "share", "own_s")


def matches(run: RunSpec, where: dict[str, str]) -> bool:
    """Whether the run's swept values (full or short column names) equal ``where``'s."""
    for key, wanted in where.items():
        columns = [column for column in run.swept if column == key or column.endswith(f".{key}")]
        if not columns or any(str(run.swept[column]) != wanted for column in columns):
            return False
    return True


def select(config_path: Path, where: dict[str, str]) -> RunSpec:
    runs = [
        run for run in expand(load_config(config_path), str(config_path)) if matches(run, where)
    ]
    if len(runs) != 1:
        raise SystemExit(f"--where selects {len(runs)} runs of {config_path}, not 1")
    return runs[0]


def phbench_rows(stats: pstats.Stats, wall: float, min_share: float) -> list[dict[str, Any]]:
    """The profile's phbench functions above ``min_share`` of ``wall``, by cumulative time."""
    root = str(Path(__file__).resolve().parents[1] / "phbench")
    rows = []
    for (path, line, name), (_, calls, own, cumulative, _) in stats.stats.items():  # type: ignore[attr-defined]
        if not path.startswith(root) or cumulative < min_share * wall:
            continue
        where = os.path.relpath(path, Path(root).parent)
        rows.append(
            {
                "function": f"{where}:{line} {name}",
                "calls": calls,
                "cumulative_s": round(cumulative, 2),
                "share": round(cumulative / wall, 3),
                "own_s": round(own, 2),
            }
        )
    return sorted(rows, key=lambda row: -row["cumulative_s"])


def run_arguments(description: str) -> argparse.ArgumentParser:
    """The arguments of a benchmark of one run of a config: CONFIG, --where, --label, --out."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("config", type=Path)
    parser.add_argument("--where", nargs="*", default=[], metavar="COLUMN=VALUE")
    parser.add_argument("--label", default="", help="text added to the result file names")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser


def main(argv: list[str] | None = None) -> None:
    parser = run_arguments(__doc__.splitlines()[0])
    parser.add_argument("--min-share", type=float, default=0.01)
    args = parser.parse_args(argv)
    where = dict(item.split("=", 1) for item in args.where)
    run = select(args.config, where)
    machine = provenance()
    profiler = cProfile.Profile()
    start = time.perf_counter()
    outcome = profiler.runcall(compute, run)
    wall = time.perf_counter() - start
    rows = phbench_rows(pstats.Stats(profiler), wall, args.min_share)
    notes = (
        f"Run {run.run_id} of `{args.config}` ({', '.join(args.where) or 'the only run'}): "
        f"status {outcome.status}, {wall:.1f} s wall under cProfile, on this machine as "
        "loaded at the start (load_1m above). Rows: phbench functions with at least "
        f"{args.min_share:.0%} of the wall time; nested rows overlap."
    )
    name = BENCHMARK + (f"-{args.label}" if args.label else "")
    print(write_results(args.out, name, machine, rows, COLUMNS, "Where one run's time goes", notes))


if __name__ == "__main__":
    main()
