"""The comparison table of a sweep: effort, terminal error and success per group of runs.

Per group (``phbench.report.data.groups``), over the test episodes of its runs on the true
plant (the ``episodes`` table; units as in ``phbench.policy.evaluation``):

- ``runs``, ``failed_runs``, ``diverged_runs``: finished runs by status (a failed run has
  no episodes; a diverged run's episodes are kept);
- ``episodes``, ``diverged_episodes``: test episodes, and those whose closed loop blew up;
- ``effort_u2_*`` (int_0^T |u|^2 dt) and ``terminal_error_*`` (|z_T - z*|): ``mean``,
  ``median`` and the 95 % interval of the mean ``lo``, ``hi``, over the episodes that did
  not diverge;
- ``success_rate`` with ``lo``, ``hi``: the fraction of all episodes with |q_T - q*| <
  0.05 rad (a diverged episode is never a success).

Intervals: ``phbench.report.bootstrap`` (runs, then episodes; the group's index is the
random stream). Best per column: the lowest mean and median effort and terminal error and
the highest success rate, in bold (Markdown ``**``, LaTeX ``\\textbf``), when at least two
groups have a value and not all values are equal.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from phbench.errors import PhbenchError
from phbench.report.bootstrap import RESAMPLES, mean_intervals
from phbench.report.data import Results, groups, short_name


@dataclass(frozen=True)
class Metric:
    """A compared quantity: ``column`` of ``episodes``; ``name`` prefixes its table columns."""

    column: str
    name: str
    markdown: str
    latex: str
    lower_is_better: bool
    rate: bool = False


METRICS: tuple[Metric, ...] = (
    Metric("effort_u2", "effort_u2", "effort ∫u² dt", r"effort $\int \lVert u\rVert^2 dt$", True),
    Metric(
        "terminal_error",
        "terminal_error",
        "terminal error ‖z_T − z*‖",
        r"terminal error $\lVert z_T - z^*\rVert$",
        True,
    ),
    Metric("success", "success_rate", "success", "success", False, rate=True),
)
COUNTS: tuple[tuple[str, str, str], ...] = (
    ("runs", "runs", "runs"),
    ("failed_runs", "failed", "failed"),
    ("diverged_runs", "diverged", "diverged"),
    ("episodes", "episodes", "episodes"),
    ("diverged_episodes", "div. ep.", "div.\\ ep."),
)


def _values(metric: Metric, episodes: pd.DataFrame) -> np.ndarray:
    """The metric per episode; NaN for a diverged episode's effort and error."""
    values = episodes[metric.column].to_numpy(dtype=float)
    if metric.rate:
        return values
    return np.where(episodes["diverged"].to_numpy(dtype=bool), np.nan, values)


def _statistic(values: np.ndarray, median: bool) -> float:
    kept = values[~np.isnan(values)]
    if not kept.size:
        return float("nan")
    return float(np.median(kept) if median else kept.mean())


def comparison_table(
    results: Results, by: list[str], *, resamples: int = RESAMPLES, seed: int = 0
) -> pd.DataFrame:
    """One row per group: the ``by`` columns and the columns of the module docstring."""
    episodes = results.table("episodes")
    if episodes is None:
        raise PhbenchError(
            f"{results.folder}: no episodes table (reports compare the test episodes of "
            "policy and colearn sweeps)"
        )
    runs = results.runs.set_index("run_id")
    rows = []
    for stream, group in enumerate(groups(results, by)):
        status = runs.loc[list(group.run_ids), "status"]
        parts = [episodes[episodes["run_id"] == run_id] for run_id in group.run_ids]
        mine = pd.concat(parts, ignore_index=True)
        row: dict[str, object] = dict(zip(by, group.values, strict=True))
        row |= {
            "runs": len(group.run_ids),
            "failed_runs": int((status == "failed").sum()),
            "diverged_runs": int((status == "diverged").sum()),
            "episodes": len(mine),
            "diverged_episodes": int(mine["diverged"].sum()) if len(mine) else 0,
        }
        values = {metric.name: _values(metric, mine) for metric in METRICS}
        intervals = mean_intervals(
            values, [len(part) for part in parts], resamples=resamples, seed=seed, stream=stream
        )
        for metric in METRICS:
            prefix = metric.name
            row[prefix if metric.rate else f"{prefix}_mean"] = _statistic(values[prefix], False)
            row[f"{prefix}_lo"], row[f"{prefix}_hi"] = intervals[prefix]
            if not metric.rate:
                row[f"{prefix}_median"] = _statistic(values[prefix], True)
        rows.append(row)
    return pd.DataFrame(rows)


def best_rows(values: pd.Series, lower_is_better: bool, digits: int = 4) -> set[int]:
    """Row positions holding the best finite value at ``digits`` significant digits (the
    printed precision, so equal-looking values tie), when at least two rows have one and
    they are not all equal."""
    shown = [float(f"{value:.{digits}g}") for value in values.astype(float)]
    finite = [value for value in shown if math.isfinite(value)]
    if len(finite) < 2 or len(set(finite)) == 1:
        return set()
    best = min(finite) if lower_is_better else max(finite)
    return {i for i, value in enumerate(shown) if value == best}


def _number(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:.4g}"


def _interval(mean: float, low: float, high: float, rate: bool) -> str:
    if math.isnan(mean):
        return "–"
    if rate:
        return f"{100 * mean:.1f} % [{100 * low:.1f}, {100 * high:.1f}]"
    return f"{_number(mean)} [{_number(low)}, {_number(high)}]"


LATEX_SPECIAL = {"&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{", "}": r"\}"}


def latex_escape(text: str) -> str:
    """Text with LaTeX's special characters escaped (``pd_plus`` -> ``pd\\_plus``)."""
    return "".join(LATEX_SPECIAL.get(char, char) for char in text)


Cell = Callable[[pd.Series], str]


def _columns() -> list[tuple[str, Cell, bool | None]]:
    """(table column, its cell text, lower is better or None: not compared) in order."""
    columns: list[tuple[str, Cell, bool | None]] = [
        (column, lambda row, c=column: str(int(row[c])), None) for column, _, _ in COUNTS
    ]
    for metric in METRICS:
        mean = metric.name if metric.rate else f"{metric.name}_mean"

        def interval(row: pd.Series, m: Metric = metric, key: str = mean) -> str:
            return _interval(row[key], row[f"{m.name}_lo"], row[f"{m.name}_hi"], m.rate)

        columns.append((mean, interval, metric.lower_is_better))
        if not metric.rate:
            median = f"{metric.name}_median"
            columns.append((median, lambda row, c=median: _number(row[c]), True))
    return columns


def _header(by: list[str], latex: bool) -> list[str]:
    ci = r"[95\,\% CI]" if latex else "[95 % CI]"
    header = [latex_escape(short_name(c)) if latex else short_name(c) for c in by]
    header += [latex_title if latex else title for _, title, latex_title in COUNTS]
    for metric in METRICS:
        title = metric.latex if latex else metric.markdown
        header.append(f"{title} {ci}" if metric.rate else f"{title} mean {ci}")
        if not metric.rate:
            header.append(f"{title} median")
    return header


def table_cells(
    table: pd.DataFrame, by: list[str], bold: Callable[[str], str], latex: bool
) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of text cells, LaTeX-escaped when ``latex``; best values ``bold``."""
    columns = _columns()
    best = {
        column: best_rows(table[column], lower, 3 if column == "success_rate" else 4)
        if lower is not None
        else set()
        for column, _, lower in columns
    }
    rows = []
    for position, (_, row) in enumerate(table.iterrows()):
        cells = [latex_escape(str(row[c])) if latex else str(row[c]) for c in by]
        for column, text, _ in columns:
            cell = text(row)
            if latex:
                cell = cell.replace(" %", r"\,\%").replace("–", "--")
            cells.append(bold(cell) if position in best[column] else cell)
        rows.append(cells)
    return _header(by, latex), rows


def markdown_table(table: pd.DataFrame, by: list[str]) -> str:
    """The table in Markdown, best values in bold."""
    header, rows = table_cells(table, by, lambda cell: f"**{cell}**", latex=False)
    align = ["---" if i < len(by) else "---:" for i in range(len(header))]
    lines = ["| " + " | ".join(cells) + " |" for cells in [header, align, *rows]]
    return "\n".join(lines) + "\n"


def latex_table(table: pd.DataFrame, by: list[str]) -> str:
    """The table as a booktabs ``tabular``, best values in ``\\textbf``."""
    header, rows = table_cells(table, by, lambda cell: f"\\textbf{{{cell}}}", latex=True)
    spec = "l" * len(by) + "r" * (len(header) - len(by))
    lines = [f"\\begin{{tabular}}{{{spec}}}", r"\toprule", " & ".join(header) + r" \\"]
    lines.append(r"\midrule")
    lines += [" & ".join(cells) + r" \\" for cells in rows]
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
