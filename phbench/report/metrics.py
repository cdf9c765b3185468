"""The report of a store without controller evaluations (a ``simulate`` sweep, or any kind
whose runs record only summary metrics): the runs' ``metric.*`` columns per group.

Per group (``phbench.report.data.groups``): ``seeds``, ``runs``, ``failed_runs``,
``diverged_runs``, and per metric of the ``runs`` table (``metric.NAME``) its mean over the
group's finished runs that recorded it with the 95 % interval of that mean
(``phbench.report.bootstrap`` over runs; NaN with one run, "–" with none).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from phbench.report.bootstrap import RESAMPLES, mean_interval
from phbench.report.data import Results, groups, short_name, value_text
from phbench.report.tables import latex_escape, latex_tabular, seeds_of

PREFIX = "metric."


def metric_names(results: Results) -> list[str]:
    """The metrics the runs record (``metric.NAME`` columns), in table order."""
    return [column[len(PREFIX) :] for column in results.runs.columns if column.startswith(PREFIX)]


def metrics_table(
    results: Results, by: list[str], *, resamples: int = RESAMPLES, seed: int = 0
) -> pd.DataFrame:
    """One row per group (see the module)."""
    runs = results.runs.set_index("run_id")
    names = metric_names(results)
    rows = []
    for stream, group in enumerate(groups(results, by)):
        mine = runs.loc[list(group.run_ids)]
        row: dict[str, object] = dict(zip(by, group.values, strict=True))
        row |= {
            "seeds": seeds_of(results, group.run_ids),
            "runs": len(mine),
            "failed_runs": int((mine["status"] == "failed").sum()),
            "diverged_runs": int((mine["status"] == "diverged").sum()),
        }
        finished = mine[mine["status"] != "failed"]
        for name in names:
            values = finished[PREFIX + name].to_numpy(dtype=float)
            finite = values[~np.isnan(values)]  # a run that did not record this metric: NaN
            low, high = (
                mean_interval(finite[:, None], resamples=resamples, seed=seed, stream=stream)
                if len(finite) > 1
                else (math.nan, math.nan)
            )
            row[f"{name}_mean"] = float(finite.mean()) if len(finite) else math.nan
            row[f"{name}_lo"], row[f"{name}_hi"] = low, high
        rows.append(row)
    return pd.DataFrame(rows)


def _cell(row: pd.Series, name: str) -> str:
    mean, low, high = (row[f"{name}_{part}"] for part in ("mean", "lo", "hi"))
    if math.isnan(mean):
        return "–"
    return f"{mean:.4g}" if math.isnan(low) else f"{mean:.4g} [{low:.4g}, {high:.4g}]"


def metric_cells(
    table: pd.DataFrame, by: list[str], names: list[str]
) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of text cells."""
    counts = ("seeds", "runs", "failed_runs", "diverged_runs")
    header = [short_name(c) for c in by] + ["seeds", "runs", "failed", "diverged"]
    header += [f"{name} mean [95 % CI]" for name in names]
    rows = [
        [value_text(row[c]) for c in by]
        + [str(int(row[c])) for c in counts]
        + [_cell(row, name) for name in names]
        for _, row in table.iterrows()
    ]
    return header, rows


#: the caption of a table of the runs' summary metrics
METRICS_NOTE = (
    "Means of the runs' summary metrics per group; 95 % intervals by bootstrap over the "
    "runs (none for a group of one run). These runs evaluate no controller, so there are "
    "no effort, error or success columns."
)


def markdown_metrics(
    table: pd.DataFrame, by: list[str], names: list[str], note: str = METRICS_NOTE
) -> str:
    """The metrics table in Markdown and its caption ``note``."""
    header, rows = metric_cells(table, by, names)
    align = ["---" if i < len(by) else "---:" for i in range(len(header))]
    lines = ["| " + " | ".join(cells) + " |" for cells in [header, align, *rows]]
    return "\n".join(lines) + "\n\n" + note + "\n"


def latex_metrics(table: pd.DataFrame, by: list[str], names: list[str]) -> str:
    """The metrics table as a booktabs ``tabular``."""
    header, rows = metric_cells(table, by, names)
    cells = [[latex_escape(cell).replace("–", "--") for cell in row] for row in rows]
    return latex_tabular([latex_escape(title) for title in header], cells, len(by))
