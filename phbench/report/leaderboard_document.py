"""The leaderboard's runs, read from the archive and a results folder, and its Markdown.

The baselines' runs of a suite task are read from ``ARCHIVE/suite-vN/TASK`` and a scored
controller's from ``RESULTS/suite-vN/TASK``; only the runs of the suite's task configs count
(by run id, which encodes the whole spec), so runs of another suite version or of other
settings in those folders are never mixed in. Missing runs are an error that says which
command makes them. Scores and intervals: ``phbench.report.leaderboard``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from phbench.errors import PhbenchError
from phbench.report.data import CONTROLLER, Results, load_results
from phbench.report.leaderboard import (
    PARADIGM,
    ScoreMatrix,
    TaskRuns,
    aggregate_table,
    improvement_table,
    normalised,
    profile_table,
    reference_efforts,
    resampled,
    run_scores,
    score_matrix,
)
from phbench.report.tables import comparison_table, markdown_table
from phbench.sweep.suite import Suite, SuiteTask

RESAMPLES = 2000
NO_REFERENCE = (
    "No task has a reference effort (no baseline run reaches the success level on any "
    "task): no scores across tasks.\n"
)


def _runs_of(folder: Path, run_ids: set[str], make: str) -> Results:
    """The finished runs of ``run_ids`` in ``folder``; an error naming the missing ones'
    count and the command ``make`` that runs them."""
    try:
        results = load_results(folder) if folder.is_dir() else None
    except PhbenchError:
        results = None
    found = set() if results is None else set(results.runs["run_id"]) & run_ids
    if len(found) < len(run_ids):
        raise PhbenchError(
            f"{folder}: {len(run_ids) - len(found)} of {len(run_ids)} runs missing ({make})"
        )
    assert results is not None
    return results


def _merged(parts: list[tuple[Results, set[str]]], folder: Path) -> Results:
    """One ``Results`` of the runs ``ids`` of each part, table by table."""
    names = {name for results, _ in parts for name in results.tables}
    tables = {}
    for name in sorted(names):
        frames = [
            results.tables[name][results.tables[name]["run_id"].isin(ids)]
            for results, ids in parts
            if name in results.tables
        ]
        tables[name] = pd.concat(frames, ignore_index=True)
    return Results(folder, tables, [CONTROLLER])


def task_runs(
    suite: Suite, task: SuiteTask, archive: Path, results: Path, controllers: list[str]
) -> list[TaskRuns]:
    """The leaderboard tasks of one suite task (one per paradigm): the baselines' runs from
    ``archive`` and each of ``controllers``' from ``results``."""
    baseline_ids = {run.run_id for run in task.runs(suite.baselines)}
    folder = task.folder(archive)
    make = f"phbench sweep {task.path} --results {archive}"
    parts = [(_runs_of(folder, baseline_ids, make), baseline_ids)]
    for controller in controllers:
        ids = {run.run_id for run in task.runs([controller])}
        make = f"phbench leaderboard --controller {controller}"
        parts.append((_runs_of(task.folder(results), ids, make), ids))
    merged = _merged(parts, folder)
    paradigms = list(dict.fromkeys(merged.runs[PARADIGM]))
    return [
        TaskRuns(task.name, task.title, str(paradigm), _paradigm(merged, paradigm))
        for paradigm in paradigms
    ]


def _paradigm(results: Results, paradigm: object) -> Results:
    """The runs of one paradigm."""
    ids = set(results.runs.loc[results.runs[PARADIGM] == paradigm, "run_id"])
    tables = {name: frame[frame["run_id"].isin(ids)] for name, frame in results.tables.items()}
    return Results(results.folder, tables, results.swept)


@dataclass(frozen=True)
class Leaderboard:
    """Everything the leaderboard shows (see ``phbench.report.leaderboard``)."""

    suite: Suite
    controllers: list[str]
    tasks: list[TaskRuns]
    scores: pd.DataFrame
    reference: pd.Series
    matrix: ScoreMatrix | None
    samples: np.ndarray | None
    per_task: list[pd.DataFrame]


def leaderboard(
    suite: Suite,
    archive: Path,
    results: Path,
    controllers: list[str],
    *,
    resamples: int = RESAMPLES,
    seed: int = 0,
) -> Leaderboard:
    """Score the baselines and ``controllers`` on every task of ``suite``."""
    tasks = [
        part
        for task in suite.tasks
        for part in task_runs(suite, task, archive, results, controllers)
    ]
    scores = pd.concat([run_scores(task) for task in tasks], ignore_index=True)
    reference = reference_efforts(scores, suite.baselines)
    scores = normalised(scores, reference)
    controllers = [*suite.baselines, *controllers]
    matrix = score_matrix(scores, controllers) if reference.notna().any() else None
    samples = None if matrix is None else resampled(matrix, resamples, seed)
    per_task = [
        comparison_table(task.results, [CONTROLLER], resamples=resamples, seed=seed)
        for task in tasks
    ]
    return Leaderboard(suite, controllers, tasks, scores, reference, matrix, samples, per_task)


def _cell(value: float, low: float, high: float) -> str:
    return f"{value:.3g} [{low:.3g}, {high:.3g}]"


def _rate_cell(value: tuple[float, float, float]) -> str:
    point, low, high = value
    return f"{100 * point:.0f} % [{100 * low:.0f}, {100 * high:.0f}]"


def _pipe(header: list[str], rows: list[list[str]], left: int = 1) -> str:
    align = ["---" if i < left else "---:" for i in range(len(header))]
    return "\n".join("| " + " | ".join(cells) + " |" for cells in [header, align, *rows])


def markdown_aggregate(board: Leaderboard) -> str:
    assert board.matrix is not None and board.samples is not None
    """The across-task table, its caption and the tasks left out."""
    table = aggregate_table(board.matrix, board.samples)
    header = ["controller", "tasks", "runs", "IQM score [95 % CI]", "mean score [95 % CI]"]
    header += ["median score", "runs at the success level"]
    rows = [
        [
            str(row["controller"]),
            str(row["tasks"]),
            str(row["runs"]),
            _cell(row["iqm"], row["iqm_lo"], row["iqm_hi"]),
            _cell(row["mean"], row["mean_lo"], row["mean_hi"]),
            f"{row['median']:.3g}",
            f"{row['reached_runs']}/{row['runs']}",
        ]
        for _, row in table.iterrows()
    ]
    seeds = ", ".join(str(seed) for seed in board.matrix.seeds)
    text = _pipe(header, rows) + (
        f"\n\nScore of a run: E_ref / E when at least 95 % of its test states succeed, else 0 "
        f"(E its mean effort ∫u² dt, E_ref the task's reference effort below); "
        f"{len(board.matrix.tasks)} tasks x {len(board.matrix.seeds)} training seeds ({seeds}) "
        "per controller; 95 % intervals by a stratified bootstrap over tasks and seeds "
        f"({board.samples.shape[1]} resamples)."
    )
    left_out = board.reference[board.reference.isna()]
    if len(left_out):
        names = ", ".join(f"{task}, {paradigm}" for task, paradigm in left_out.index)
        text += f" Left out (no baseline run reaches the success level): {names}."
    return text + "\n"


def markdown_improvement(board: Leaderboard) -> str:
    assert board.matrix is not None and board.samples is not None
    """P(row better than column) with intervals."""
    table = improvement_table(board.matrix, board.samples)
    others = board.matrix.controllers
    header = ["controller", *[f"P(> {other})" for other in others]]
    rows = []
    for _, row in table.iterrows():
        cells = [str(row["controller"])]
        for other in others:
            value = row.get(other)
            cells.append("–" if not isinstance(value, tuple) else _cell(*value))
        rows.append(cells)
    caption = (
        "P(X > Y): the chance that the row's score beats the column's on a random task and "
        "seed of each (ties count 1/2), the mean over tasks; 95 % stratified-bootstrap "
        "intervals."
    )
    return _pipe(header, rows) + "\n\n" + caption + "\n"


def markdown_profile(board: Leaderboard) -> str:
    assert board.matrix is not None and board.samples is not None
    """The performance profile at a few thresholds."""
    table = profile_table(board.matrix, board.samples)
    columns = [column for column in table.columns if column != "controller"]
    rows = [
        [str(row["controller"]), *[_rate_cell(row[column]) for column in columns]]
        for _, row in table.iterrows()
    ]
    caption = (
        "Performance profile: the fraction of each controller's runs (tasks x seeds) whose "
        "score exceeds the threshold (s > 0: the runs that do the task; s > 1: those that "
        "also spend less than the reference), with 95 % stratified-bootstrap intervals."
    )
    return _pipe(["controller", *columns], rows) + "\n\n" + caption + "\n"


def markdown_reference(board: Leaderboard) -> str:
    """E_ref per task and the baseline runs it is the median of."""
    scores = board.scores
    rows = []
    for (task, paradigm), value in board.reference.items():
        mine = scores[(scores["task"] == task) & (scores["paradigm"] == paradigm)]
        baseline = mine[mine["controller"].isin(board.suite.baselines)]
        reached = int(baseline["reached"].sum())
        rows.append(
            [
                f"{task}, {paradigm}",
                "–" if np.isnan(value) else f"{value:.4g}",
                f"{reached}/{len(baseline)}",
            ]
        )
    header = ["task", "E_ref (median effort ∫u² dt)", "baseline runs at the success level"]
    return _pipe(header, rows) + "\n"


def markdown_leaderboard(board: Leaderboard) -> str:
    """The whole leaderboard: across tasks, then each task's table."""
    suite = board.suite
    controllers = ", ".join(board.controllers)
    parts = [
        f"## Suite v{suite.version} leaderboard\n",
        f"Controllers: {controllers}. Suite: `{suite.folder}`.\n",
        "### Across tasks\n",
    ]
    if board.matrix is None:
        parts.append(NO_REFERENCE)
    else:
        parts += [
            markdown_aggregate(board),
            "### Probability of improvement\n",
            markdown_improvement(board),
            "### Performance profile\n",
            markdown_profile(board),
        ]
    parts += ["### Reference efforts\n", markdown_reference(board)]
    for task, table in zip(board.tasks, board.per_task, strict=True):
        parts.append(f"### {task.title}, {task.paradigm} (`{task.task}`)\n")
        parts.append(markdown_table(table, [CONTROLLER], compact=True))
    return "\n".join(parts)
