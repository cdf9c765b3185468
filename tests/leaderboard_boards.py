"""A leaderboard of made-up runs (importable as ``leaderboard_boards`` with tests/ on the
path): two tasks, three controllers, three seeds, computed in milliseconds, for the tests
of its tables and pages. ``mine`` spends half the baselines' effort, ``pd_plus`` fails its
seed 2 on task ``b`` (no episodes) and ``oes`` misses the success level on seed 1 of ``a``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from phbench.report.data import CONTROLLER, Results
from phbench.report.leaderboard import PARADIGM, TaskRuns
from phbench.report.leaderboard_document import Leaderboard, scored
from phbench.sweep.suite import Suite

CONTROLLERS = ("pd_plus", "oes", "mine")
EFFORT = {"pd_plus": 10.0, "oes": 8.0, "mine": 4.0}
EPISODES = 6


def _episodes(run_id: str, effort: float, successes: int, rng: np.random.Generator) -> list:
    return [
        {
            "run_id": run_id,
            "episode": episode,
            "effort_u2": effort * (1 + 0.1 * rng.random()),
            "terminal_error": 0.01 * (1 + rng.random()),
            "success": episode < successes,
            "diverged": False,
        }
        for episode in range(EPISODES)
    ]


def task(name: str, rng: np.random.Generator) -> TaskRuns:
    """One task's made-up runs of every controller and seed."""
    runs, episodes = [], []
    for controller in CONTROLLERS:
        for seed in range(3):
            run_id = f"{name}-{controller}-{seed}"
            failed = (name, controller, seed) == ("b", "pd_plus", 2)
            missed = (name, controller, seed) == ("a", "oes", 1)
            runs.append(
                {
                    "run_id": run_id,
                    "seed": seed,
                    "status": "failed" if failed else "ok",
                    CONTROLLER: controller,
                    PARADIGM: "exact",
                    "started_at": f"2026-12-25T10:00:{len(runs):02d}",
                    "wall_time_s": 1.0,
                    "provenance.host": "here",
                }
            )
            if not failed:
                successes = EPISODES - 2 if missed else EPISODES
                episodes += _episodes(run_id, EFFORT[controller], successes, rng)
    tables = {"runs": pd.DataFrame(runs), "episodes": pd.DataFrame(episodes)}
    return TaskRuns(name, f"Task {name}", "exact", Results(Path(name), tables, [CONTROLLER]))


def board(resamples: int = 500) -> Leaderboard:
    """The made-up leaderboard: baselines pd_plus and oes, the scored controller mine."""
    rng = np.random.default_rng(0)
    suite = Suite(1, ("pd_plus", "oes"), (), Path("suite"))
    return scored(suite, list(CONTROLLERS), [task("a", rng), task("b", rng)], resamples=resamples)
