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


class MissingRunsError(PhbenchError):
    """A task folder lacks runs the leaderboard needs; the message names their count, the
    folder and the command that makes them."""


def _runs_of(folder: Path, run_ids: set[str], make: str) -> Results:
    """The finished runs of ``run_ids`` in ``folder``; a ``MissingRunsError`` naming the
    missing ones' count and the command ``make`` that runs them."""
    try:
        results = load_results(folder) if folder.is_dir() else None
    except PhbenchError:
        results = None
    found = set() if results is None else set(results.runs["run_id"]) & run_ids
    if len(found) < len(run_ids):
        raise MissingRunsError(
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
    make = f"phbench sweep {task.path} --results {archive} --reuse {archive}"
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
    """Score the baselines and ``controllers`` on every task of ``suite``; one error that
    names every task folder with missing runs."""
    tasks, missing = [], []
    for task in suite.tasks:
        try:
            tasks += task_runs(suite, task, archive, results, controllers)
        except MissingRunsError as error:
            missing.append(str(error))
    if missing:
        raise PhbenchError("; ".join(missing))
    return scored(suite, [*suite.baselines, *controllers], tasks, resamples=resamples, seed=seed)


def scored(
    suite: Suite,
    controllers: list[str],
    tasks: list[TaskRuns],
    *,
    resamples: int = RESAMPLES,
    seed: int = 0,
) -> Leaderboard:
    """The leaderboard of ``controllers`` (the suite's baselines first) over the runs of
    ``tasks``: scores, the reference efforts, the bootstrap and the per-task tables."""
    scores = pd.concat([run_scores(task) for task in tasks], ignore_index=True)
    reference = reference_efforts(scores, suite.baselines)
    scores = normalised(scores, reference)
    matrix = score_matrix(scores, controllers) if reference.notna().any() else None
    samples = None if matrix is None else resampled(matrix, resamples, seed)
    per_task = [
        comparison_table(task.results, [CONTROLLER], resamples=resamples, seed=seed)
        for task in tasks
    ]
    return Leaderboard(suite, controllers, tasks, scores, reference, matrix, samples, per_task)


@dataclass(frozen=True)
class Cells:
    """A table as text cells, for Markdown and the HTML page alike: its ``title``, the
    ``header`` and ``rows``, and the ``caption`` that explains it."""

    title: str
    header: list[str]
    rows: list[list[str]]
    caption: str = ""

    def markdown(self) -> str:
        """A pipe table (the first column left-aligned), the caption below."""
        align = ["---" if i == 0 else "---:" for i in range(len(self.header))]
        lines = ["| " + " | ".join(cells) + " |" for cells in [self.header, align, *self.rows]]
        return "\n".join(lines) + (f"\n\n{self.caption}" if self.caption else "") + "\n"


def _interval(value: float, low: float, high: float) -> str:
    return f"{value:.3g} [{low:.3g}, {high:.3g}]"


def _rate(value: tuple[float, float, float]) -> str:
    point, low, high = value
    return f"{100 * point:.0f} % [{100 * low:.0f}, {100 * high:.0f}]"


def _scored_parts(board: Leaderboard) -> tuple[ScoreMatrix, np.ndarray]:
    if board.matrix is None or board.samples is None:
        raise PhbenchError("no task has a reference effort: no scores across tasks")
    return board.matrix, board.samples


def aggregate_cells(board: Leaderboard) -> Cells:
    """The across-task scores per controller, best IQM first; the caption says what a score
    is, how many tasks and seeds stand behind it, and which tasks were left out."""
    matrix, samples = _scored_parts(board)
    table = aggregate_table(matrix, samples)
    header = ["controller", "tasks", "runs", "IQM score [95 % CI]", "mean score [95 % CI]"]
    header += ["median score", "runs at the success level"]
    rows = [
        [
            str(row["controller"]),
            str(row["tasks"]),
            str(row["runs"]),
            _interval(row["iqm"], row["iqm_lo"], row["iqm_hi"]),
            _interval(row["mean"], row["mean_lo"], row["mean_hi"]),
            f"{row['median']:.3g}",
            f"{row['reached_runs']}/{row['runs']}",
        ]
        for _, row in table.iterrows()
    ]
    seeds = ", ".join(str(seed) for seed in matrix.seeds)
    caption = (
        "Score of a run: E_ref / E when at least 95 % of its test states succeed, else 0 "
        "(E its mean effort ∫u² dt, E_ref the task's reference effort); "
        f"{len(matrix.tasks)} tasks x {len(matrix.seeds)} training seeds ({seeds}) per "
        "controller; 95 % intervals by a stratified bootstrap over tasks and seeds "
        f"({samples.shape[1]} resamples)."
    )
    left_out = board.reference[board.reference.isna()]
    if len(left_out):
        names = ", ".join(f"{task}, {paradigm}" for task, paradigm in left_out.index)
        caption += f" Left out (no baseline run reaches the success level): {names}."
    return Cells("Scores across tasks", header, rows, caption)


def improvement_cells(board: Leaderboard) -> Cells:
    """P(row controller better than column controller) with intervals."""
    matrix, samples = _scored_parts(board)
    table = improvement_table(matrix, samples)
    header = ["controller", *[f"P(> {other})" for other in matrix.controllers]]
    rows = [
        [
            str(row["controller"]),
            *[
                _interval(*row[other]) if isinstance(row.get(other), tuple) else "–"
                for other in matrix.controllers
            ],
        ]
        for _, row in table.iterrows()
    ]
    caption = (
        "P(X > Y): the chance that the row's score beats the column's on a random task and "
        "seed of each (ties count 1/2), the mean over tasks; 95 % stratified-bootstrap "
        "intervals."
    )
    return Cells("Probability of improvement", header, rows, caption)


def profile_cells(board: Leaderboard) -> Cells:
    """The performance profile at a few thresholds."""
    matrix, samples = _scored_parts(board)
    table = profile_table(matrix, samples)
    columns = [column for column in table.columns if column != "controller"]
    rows = [
        [str(row["controller"]), *[_rate(row[column]) for column in columns]]
        for _, row in table.iterrows()
    ]
    caption = (
        "Performance profile: the fraction of each controller's runs (tasks x seeds) whose "
        "score exceeds the threshold (s > 0: the runs that do the task; s > 1: those that "
        "also spend less than the reference), with 95 % stratified-bootstrap intervals."
    )
    return Cells("Performance profile", ["controller", *columns], rows, caption)


def reference_cells(board: Leaderboard) -> Cells:
    """E_ref per task and how many baseline runs it is the median of."""
    scores = board.scores
    rows = []
    for (task, paradigm), value in board.reference.items():
        mine = scores[(scores["task"] == task) & (scores["paradigm"] == paradigm)]
        baseline = mine[mine["controller"].isin(board.suite.baselines)]
        effort = "–" if np.isnan(value) else f"{value:.4g}"
        rows.append(
            [f"{task}, {paradigm}", effort, f"{int(baseline['reached'].sum())}/{len(baseline)}"]
        )
    header = ["task", "E_ref (median effort ∫u² dt)", "baseline runs at the success level"]
    return Cells("Reference efforts", header, rows)


def heading(board: Leaderboard) -> str:
    """The leaderboard's first line: the controllers (baselines first) and the tasks, in
    words that do not depend on where the suite's folder lies."""
    controllers = ", ".join(board.controllers)
    baselines = ", ".join(board.suite.baselines)
    return (
        f"Controllers: {controllers} (baselines: {baselines}), on {len(board.tasks)} tasks "
        f"of suite v{board.suite.version}."
    )


def markdown_leaderboard(board: Leaderboard) -> str:
    """The whole leaderboard: across tasks, then each task's table."""
    parts = [
        f"## Suite v{board.suite.version} leaderboard\n",
        heading(board) + "\n",
        "### Across tasks\n",
    ]
    if board.matrix is None:
        parts.append(NO_REFERENCE)
    else:
        for cells in (aggregate_cells(board), improvement_cells(board), profile_cells(board)):
            if cells.title != "Scores across tasks":
                parts.append(f"### {cells.title}\n")
            parts.append(cells.markdown())
    parts += ["### Reference efforts\n", reference_cells(board).markdown()]
    for task, table in zip(board.tasks, board.per_task, strict=True):
        parts.append(f"### {task.title}, {task.paradigm} (`{task.task}`)\n")
        parts.append(markdown_table(table, [CONTROLLER], compact=True))
    return "\n".join(parts)
