"""The leaderboard's results page: ``phbench leaderboard --html DIR`` writes ``DIR/index.html``.

One self-contained page (``phbench.report.html_page``) with the tables that the Markdown
leaderboard prints, from the same cells (``phbench.report.leaderboard_document``) and so
the same numbers: the scores across tasks, the probability of improvement, the performance
profile (a table and a figure of F(tau) with its 95 % bootstrap band), the reference
efforts, and per task its comparison table with the best values in bold. Each task opens to
its runs, one row per controller and training seed (status, effort, success rate, whether
it reaches the success level, score); last, the provenance of every run.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from phbench.report.data import CONTROLLER
from phbench.report.html_page import Figure, Page, Section, Table, write_page
from phbench.report.html_report import STRONG, marked_table, provenance
from phbench.report.leaderboard import TaskRuns, profile
from phbench.report.leaderboard_document import (
    NO_REFERENCE,
    Cells,
    Leaderboard,
    aggregate_cells,
    heading,
    improvement_cells,
    profile_cells,
    reference_cells,
)
from phbench.report.style import COLUMN, RC, controller_colour, figure
from phbench.report.tables import caption, table_cells

#: points of the profile figure's threshold axis
PROFILE_POINTS = 200
FIGURE_DPI = 150


def cells_table(cells: Cells) -> Table:
    """A page table of text cells: the first column names the row, the others are numbers."""
    frame = pd.DataFrame(cells.rows, columns=cells.header)
    return Table(cells.title, frame, cells.caption, 1, frozenset(range(1, len(cells.header))))


def profile_png(board: Leaderboard) -> bytes:
    """F(tau) of every controller over thresholds from 0 to past the largest score, with
    its 95 % stratified-bootstrap band, as PNG bytes."""
    assert board.matrix is not None and board.samples is not None
    top = float(np.nanmax(board.matrix.values))
    taus = np.linspace(0.0, 1.05 * top if top > 0 else 1.0, PROFILE_POINTS)
    with plt.rc_context(RC):
        fig, axes = figure(COLUMN, 0.75 * COLUMN)
        _draw_profile(axes[0, 0], board, taus)
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=FIGURE_DPI)
    plt.close(fig)
    return buffer.getvalue()


def _draw_profile(ax: Any, board: Leaderboard, taus: np.ndarray) -> None:
    """Each controller's F(tau) line and its bootstrap band on ``ax``."""
    assert board.matrix is not None and board.samples is not None
    for index, controller in enumerate(board.matrix.controllers):
        colour = controller_colour(controller)
        draws = profile(board.samples[index], taus)
        low, high = np.percentile(draws, [2.5, 97.5], axis=0)
        ax.fill_between(taus, low, high, color=colour, alpha=0.2, linewidth=0)
        ax.plot(taus, profile(board.matrix.values[index], taus), color=colour, label=controller)
    ax.set_xlabel("normalised score τ (E_ref / E)")
    ax.set_ylabel("fraction of runs with score > τ")
    ax.set_ylim(0.0, 1.02)
    ax.legend(frameon=False)


def across_section(board: Leaderboard) -> Section:
    """The scores across tasks, or why there are none."""
    if board.matrix is None:
        return Section("Across tasks", intro=NO_REFERENCE)
    tables = [cells_table(cells(board)) for cells in (aggregate_cells, improvement_cells)]
    tables.append(cells_table(profile_cells(board)))
    drawn = Figure(
        "Performance profile: the fraction of each controller's runs whose score exceeds "
        "tau, with its 95 % stratified-bootstrap band.",
        profile_png(board),
        "Performance profile",
    )
    return Section("Across tasks", tables=tables, figures=[drawn])


def task_runs_table(board: Leaderboard, task: TaskRuns) -> Table:
    """The task's runs, one row per controller and seed, with their scores."""
    scores = board.scores
    mine = scores[(scores["task"] == task.task) & (scores["paradigm"] == task.paradigm)]
    frame = mine[["controller", "seed", "status", "effort", "reached", "score"]]
    return Table("Runs", frame.reset_index(drop=True), key_columns=2)


def task_section(board: Leaderboard, task: TaskRuns, table: pd.DataFrame) -> Section:
    """One task: its comparison table by controller (best values in bold) and its runs."""
    header, rows = table_cells(table, [CONTROLLER], lambda cell: STRONG + cell, latex=False)
    numbers = range(1, len(header))
    compared = marked_table("By controller", header, rows, caption(table), 1, numbers)
    return Section(
        f"{task.title}, {task.paradigm} ({task.task})",
        tables=[compared, task_runs_table(board, task)],
    )


def runs_provenance(board: Leaderboard) -> pd.DataFrame:
    """Every run of the leaderboard with its task, paradigm and provenance."""
    frames = [
        provenance(task.results).assign(task=task.task, paradigm=task.paradigm)
        for task in board.tasks
    ]
    merged = pd.concat(frames, ignore_index=True)
    first = ["run_id", "task", "paradigm"]
    return merged[first + [column for column in merged.columns if column not in first]]


def leaderboard_page(board: Leaderboard) -> Page:
    """The page of ``board``: across tasks, the reference efforts, each task."""
    per_task = [
        task_section(board, task, table)
        for task, table in zip(board.tasks, board.per_task, strict=True)
    ]
    sections = [
        across_section(board),
        Section("Reference efforts", tables=[cells_table(reference_cells(board))]),
        Section("Per task", intro="Open a task for its table and runs.", details=per_task),
    ]
    title = f"Suite v{board.suite.version} leaderboard"
    return Page(title, heading(board), sections, runs_provenance(board))


def write_leaderboard_html(board: Leaderboard, directory: Path) -> Path:
    """Write the leaderboard's page to ``directory/index.html`` and return its path."""
    return write_page(leaderboard_page(board), directory)
