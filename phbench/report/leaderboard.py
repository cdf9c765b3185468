"""The leaderboard of a standard suite (``phbench.sweep.suite``): per task and across tasks.

A *task* of the leaderboard is a suite task on one paradigm (``torsional-swingup, exact``).
Per task, the comparison table of ``phbench.report.tables`` by controller: effort, terminal
error, success and seed reliability, with their 95 % intervals.

Across tasks, every run (one controller, one training seed, one task) gets a normalised
score

    s = E_ref / E   when the run reaches the success level (>= 95 % of its test states
                    end within the task's success radius), else s = 0,

with E the run's mean effort ∫_0^T |u|² dt over its test states (diverged ones left out) and
E_ref the task's reference effort: the median E of the baselines' runs on that task that
reach the success level (the suite version's archived built-ins, so it is fixed for the
version). s = 1 is the reference's effort, s = 2 half of it; a run that does not do the
task scores 0, so a failure counts instead of vanishing from an average. A task on which no
baseline run reaches the level has no reference and is left out of the aggregates (said
below the table).

For each controller, over its T x S scores (T tasks, S seeds):

- the interquartile mean (IQM, the mean of the middle 50 %), the mean and the median;
- the probability of improvement over each other controller Y,
  P(X > Y) = (1/T) sum_t P(s_X,t > s_Y,t), each task's term over all pairs of seeds (a tie
  counts 1/2);
- the performance profile F(tau): the fraction of its runs with s > tau (F(0): the runs
  that do the task).

95 % intervals by a stratified bootstrap over tasks and seeds: each resample draws T tasks
with replacement and, within each drawn task, S seeds with replacement, the same draws for
every controller (seeds are paired: every controller trains on the same seeds and is scored
on the same test states).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from phbench.errors import PhbenchError
from phbench.report.bootstrap import LEVEL, interquartile_mean
from phbench.report.data import CONTROLLER, SEED, Results
from phbench.report.reliability import reaches_level
from phbench.report.tables import run_episodes

PARADIGM = "experiment.options.paradigm"
#: the thresholds of the performance profile's table
PROFILE_TAUS: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0)


@dataclass(frozen=True)
class TaskRuns:
    """The runs of one leaderboard task: a suite task's runs on one paradigm.

    Attributes:
        task: the suite task's name; title: its line for tables.
        paradigm: the paradigm of these runs (``exact``, ``learned``).
        results: the runs' tables (baselines and scored controllers together).
    """

    task: str
    title: str
    paradigm: str
    results: Results

    @property
    def label(self) -> str:
        return f"{self.task}, {self.paradigm}"


def mean_effort(episodes: pd.DataFrame) -> float:
    """A run's mean effort over its test episodes that did not diverge (NaN: none)."""
    if not len(episodes):
        return float("nan")
    kept = ~episodes["diverged"].to_numpy(dtype=bool)
    efforts = episodes["effort_u2"].to_numpy(dtype=float)[kept]
    return float(efforts.mean()) if efforts.size else float("nan")


def run_scores(task: TaskRuns) -> pd.DataFrame:
    """One row per run of the task: ``task``, ``paradigm``, ``controller``, ``seed``,
    ``status``, ``effort`` (mean over its finite test episodes; NaN for a failed run) and
    ``reached`` (the success level)."""
    runs = task.results.runs
    ids = tuple(runs["run_id"])
    by_id = runs.set_index("run_id")
    rows = []
    for run_id, episodes in zip(ids, run_episodes(task.results, ids), strict=True):
        row = by_id.loc[run_id]
        rows.append(
            {
                "task": task.task,
                "paradigm": task.paradigm,
                "controller": str(row[CONTROLLER]),
                "seed": int(row[SEED]),
                "status": str(row["status"]),
                "effort": mean_effort(episodes),
                "reached": reaches_level(episodes),
            }
        )
    return pd.DataFrame(rows)


def reference_efforts(scores: pd.DataFrame, baselines: tuple[str, ...]) -> pd.Series:
    """E_ref per (task, paradigm): the median effort of the baselines' runs that reach the
    success level there (NaN where none does)."""
    keys = scores[["task", "paradigm"]].drop_duplicates()
    index = pd.MultiIndex.from_frame(keys)
    mine = scores[scores["controller"].isin(baselines) & scores["reached"]]
    medians = mine.groupby(["task", "paradigm"], sort=False)["effort"].median()
    return medians.reindex(index)


def normalised(scores: pd.DataFrame, reference: pd.Series) -> pd.DataFrame:
    """``scores`` with ``score`` = E_ref / E for a run at the success level, 0 otherwise
    (NaN on a task without a reference)."""
    e_ref = reference.reindex(pd.MultiIndex.from_frame(scores[["task", "paradigm"]])).to_numpy()
    score = np.where(scores["reached"], e_ref / scores["effort"].to_numpy(), 0.0)
    return scores.assign(score=np.where(np.isnan(e_ref), np.nan, score))


@dataclass(frozen=True)
class ScoreMatrix:
    """Scores as an array (controllers, tasks, seeds) over the tasks with a reference."""

    controllers: list[str]
    tasks: list[str]
    seeds: list[int]
    values: np.ndarray


def score_matrix(scores: pd.DataFrame, controllers: list[str]) -> ScoreMatrix:
    """The (C, T, S) scores; an error when a controller lacks a run of a task and seed."""
    scored = scores[scores["score"].notna()]
    labels = scored["task"] + ", " + scored["paradigm"]
    tasks = list(dict.fromkeys(labels))
    seeds = sorted(set(scored["seed"]))
    table = scored.assign(label=labels).set_index(["controller", "label", "seed"])["score"]
    full = pd.MultiIndex.from_product([controllers, tasks, seeds])
    missing = full.difference(table.index)
    if len(missing):
        controller, task, seed = missing[0]
        raise PhbenchError(f"{task}: no run of controller {controller} for seed {seed}")
    values = table.reindex(full).to_numpy().reshape(len(controllers), len(tasks), len(seeds))
    return ScoreMatrix(controllers, tasks, seeds, values)


def resampled(matrix: ScoreMatrix, resamples: int, seed: int) -> np.ndarray:
    """Stratified bootstrap samples of the scores, (C, B, T, S): tasks drawn with
    replacement, then seeds within each drawn task, the same draws for every controller."""
    rng = np.random.default_rng(seed)
    n_tasks, n_seeds = matrix.values.shape[1:]
    tasks = rng.integers(n_tasks, size=(resamples, n_tasks))
    seeds = rng.integers(n_seeds, size=(resamples, n_tasks, n_seeds))
    return matrix.values[:, tasks[:, :, None], seeds]


def _interval(samples: np.ndarray) -> tuple[float, float]:
    tail = 100 * (1 - LEVEL) / 2
    low, high = np.percentile(samples, [tail, 100 - tail])
    return float(low), float(high)


def _iqm(values: np.ndarray) -> np.ndarray:
    """The IQM over the last two axes (tasks, seeds) of every leading index."""
    flat = values.reshape(*values.shape[:-2], -1)
    return np.apply_along_axis(interquartile_mean, -1, flat)


def aggregate_table(matrix: ScoreMatrix, samples: np.ndarray) -> pd.DataFrame:
    """Per controller: IQM, mean and median score with intervals, and the runs at the
    success level (s > 0) of its T x S runs."""
    rows = []
    for index, controller in enumerate(matrix.controllers):
        mine, draws = matrix.values[index], samples[index]
        iqm_lo, iqm_hi = _interval(_iqm(draws))
        mean_lo, mean_hi = _interval(draws.mean(axis=(1, 2)))
        rows.append(
            {
                "controller": controller,
                "tasks": len(matrix.tasks),
                "runs": mine.size,
                "iqm": interquartile_mean(mine.ravel()),
                "iqm_lo": iqm_lo,
                "iqm_hi": iqm_hi,
                "mean": float(mine.mean()),
                "mean_lo": mean_lo,
                "mean_hi": mean_hi,
                "median": float(np.median(mine)),
                "reached_runs": int((mine > 0).sum()),
            }
        )
    return pd.DataFrame(rows).sort_values("iqm", ascending=False, kind="stable")


def improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) of score arrays (..., T, S): per task over all seed pairs (ties 1/2), then
    the mean over tasks."""
    a, b = x[..., :, :, None], y[..., :, None, :]
    wins = (a > b) + 0.5 * (a == b)
    return wins.mean(axis=(-1, -2)).mean(axis=-1)


def improvement_table(matrix: ScoreMatrix, samples: np.ndarray) -> pd.DataFrame:
    """P(row controller > column controller) with its interval, one row per controller."""
    rows = []
    for i, controller in enumerate(matrix.controllers):
        row: dict[str, object] = {"controller": controller}
        for j, other in enumerate(matrix.controllers):
            if i == j:
                continue
            low, high = _interval(improvement(samples[i], samples[j]))
            row[other] = (float(improvement(matrix.values[i], matrix.values[j])), low, high)
        rows.append(row)
    return pd.DataFrame(rows)


def profile(values: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """F(tau): the fraction of the runs (last two axes) with score > tau, (..., len(taus))."""
    flat = values.reshape(*values.shape[:-2], -1)
    return (flat[..., None, :] > taus[:, None]).mean(axis=-1)


def profile_table(matrix: ScoreMatrix, samples: np.ndarray) -> pd.DataFrame:
    """F(tau) at ``PROFILE_TAUS`` with intervals, one row per controller."""
    taus = np.asarray(PROFILE_TAUS)
    rows = []
    for index, controller in enumerate(matrix.controllers):
        point = profile(matrix.values[index], taus)
        draws = profile(samples[index], taus)
        row: dict[str, object] = {"controller": controller}
        for k, tau in enumerate(taus):
            row[f"s > {tau:g}"] = (float(point[k]), *_interval(draws[:, k]))
        rows.append(row)
    return pd.DataFrame(rows)
