"""What every figure function gets (``Context``) and returns (``Drawn``), and shared helpers."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from phbench.report.data import Group, Results, representative
from phbench.report.style import TRUE_STYLE, Look, looks


@dataclass
class Context:
    """The results, the grouping columns, the groups and their looks, and ``skipped``: why
    the figure kind being drawn left something out (``skip``), each reason once."""

    results: Results
    by: list[str]
    groups: list[Group]
    skipped: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.looks: dict[str, Look] = looks(self.groups)

    def skip(self, reason: str) -> None:
        """Record why a figure (or part of one) is not drawn, in words that name the cause:
        ``phbench.report.figures.draw_kind`` reports it in place of the kind's needs."""
        if reason not in self.skipped:
            self.skipped.append(reason)

    def look(self, group: Group) -> Look:
        return self.looks[group.label]

    def representatives(self, table: str) -> list[tuple[Group, str]]:
        """(group, run) for every group with a run in ``table`` (its lowest seed)."""
        found = [(group, representative(self.results, group, table)) for group in self.groups]
        return [(group, run) for group, run in found if run is not None]


@dataclass
class Drawn:
    """One finished figure: file stem, title and caption for ``report.md``, the figure."""

    stem: str
    title: str
    caption: str
    figure: Any


def not_drawn_for(system: str, n: int, drawn_for: str) -> str:
    """Why a figure drawn over a grid of few coordinates skips a plant:
    ``drawn for n <= 2 degrees of freedom, plant 'arm' has n = 3``."""
    return f"drawn for {drawn_for}, plant {system!r} has n = {n}"


def option(results: Results, run_id: str, name: str, default: Any = None) -> Any:
    """The run's ``experiment.options.<name>`` (``default`` when absent or missing)."""
    row = results.row(run_id)
    value = row.get(f"experiment.options.{name}")
    return default if value is None or (isinstance(value, float) and np.isnan(value)) else value


class Truth:
    """Draws reference curves (the true plant's) once: a curve equal to one already drawn
    on the same axes is skipped, so several groups on one plant show one dashed line."""

    def __init__(self) -> None:
        self.drawn: dict[int, list[np.ndarray]] = {}

    def plot(self, ax: Any, x: np.ndarray, y: np.ndarray, label: str) -> None:
        curves = self.drawn.setdefault(id(ax), [])
        if any(c.shape == y.shape and np.allclose(c, y) for c in curves):
            return
        ax.plot(x, y, label=label if not curves else None, **TRUE_STYLE)
        curves.append(y)
