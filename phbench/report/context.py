"""What every figure function gets (``Context``) and returns (``Drawn``), and shared helpers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from phbench.report.data import Group, Results, representative
from phbench.report.style import TRUE_STYLE, Look, looks


@dataclass
class Context:
    """The results, the grouping columns, the groups and their looks."""

    results: Results
    by: list[str]
    groups: list[Group]

    def __post_init__(self) -> None:
        self.looks: dict[str, Look] = looks(self.groups)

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
