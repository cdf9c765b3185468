"""Where one run of a sweep config spends its time: phbench's functions by cumulative time.

The run that ``CONFIG --where COLUMN=VALUE ...`` selects is computed in this process as a
sweep's worker computes it (``phbench.sweep.worker.compute``, nothing stored) under
``cProfile``, in W s of wall time. Rows: each phbench function whose ``cumulative_s`` (s, it
and all it calls) is at least ``--min-share`` x W, by cumulative time, with ``calls``,
``share`` = cumulative_s / W and ``own_s`` (its own lines). Nested rows overlap.
"""

from __future__ import annotations

import cProfile
import pstats
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import phbench
from benchmarks.harness import benchmark_parser, run_named, selected_run, start
from phbench.sweep.worker import compute

NAME = "run-profile"


def phbench_rows(stats: pstats.Stats, wall: float, min_share: float) -> list[dict[str, Any]]:
    """The profile's phbench functions above ``min_share`` x ``wall``, by cumulative time."""
    package = Path(phbench.__file__).resolve().parent
    rows = []
    for (path, line, name), (_, calls, own, cumulative, _) in stats.stats.items():  # type: ignore[attr-defined]
        if path.startswith(str(package)) and cumulative >= min_share * wall:
            function = f"{Path(path).relative_to(package.parent)}:{line} {name}"
            rows.append(
                {
                    "function": function,
                    "calls": calls,
                    "cumulative_s": round(cumulative, 2),
                    "share": round(cumulative / wall, 3),
                    "own_s": round(own, 2),
                }
            )
    return sorted(rows, key=lambda row: -row["cumulative_s"])


def main(argv: Sequence[str] | None = None) -> None:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0], run=True)
    parser.add_argument("--min-share", type=float, default=0.01)
    invocation = start(parser, argv)
    args = invocation.args
    run = selected_run(args.config, args.where)
    profiler = cProfile.Profile()
    began = time.perf_counter()
    outcome = profiler.runcall(compute, run)
    wall = time.perf_counter() - began
    rows = phbench_rows(pstats.Stats(profiler), wall, args.min_share)
    if not rows:
        raise SystemExit(f"error: --min-share {args.min_share}: no phbench function has it")
    invocation.write(
        NAME, "Where one run's time goes", rows, list(rows[0]),
        f"{run_named(args.config, args.where, run)}: status {outcome.status}, {wall:.1f} s "
        "wall under cProfile",
        f"rows: phbench functions with at least {args.min_share:.0%} of the wall time; "
        "nested rows overlap",
    )  # fmt: skip


if __name__ == "__main__":
    main()
