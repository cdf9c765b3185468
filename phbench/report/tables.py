"""The comparison table of a sweep: effort, terminal error and success per group of runs.

Per group (``phbench.report.data.groups``), over the test episodes of its runs on the true
plant (the ``episodes`` table; units as in ``phbench.policy.evaluation``):

- ``seeds``: distinct training seeds; ``runs``, ``failed_runs``, ``diverged_runs``:
  finished runs by status (a failed run has no episodes; a diverged run's episodes are kept);
- ``episodes``, ``diverged_episodes``: test episodes, and those whose closed loop blew up;
- ``effort_u2_*`` (int_0^T |u|^2 dt) and ``terminal_error_*`` (|z_T - z*|): ``mean``,
  the 95 % interval of the mean ``lo``, ``hi``, ``iqm`` (interquartile mean) and
  ``median``, over the episodes that did not diverge;
- ``success_rate`` with ``lo``, ``hi``: the fraction of all episodes with |q_T - q*| <
  0.05 rad (a diverged episode is never a success);
- ``reliable_runs`` of ``runs``, ``reliability`` with ``lo``, ``hi`` and ``seeds_below``:
  the runs (training seeds) whose own test episodes succeed at least 95 % of the time, their
  fraction with its exact binomial 95 % interval, and the seeds of the others
  (``phbench.report.reliability``).

Intervals: ``phbench.report.bootstrap`` (seeds, then test episodes; the group's index is the
random stream); a group of one seed has intervals over its test episodes only, and the
table's caption says so. Best per column (Markdown ``**``, LaTeX ``\\textbf``), when at
least two groups have a value and not all values are equal: the highest success rate; the
lowest mean, IQM and median effort and terminal error among the groups whose success rate
is the highest (a controller that spends less but succeeds less is not the best on effort).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from phbench.errors import PhbenchError
from phbench.report.bootstrap import RESAMPLES, episode_matrix, interquartile_mean, mean_interval
from phbench.report.data import SEED, Results, groups, short_name, value_text
from phbench.report.reliability import SUCCESS_LEVEL, reliability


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
    ("seeds", "seeds", "seeds"),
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


STATISTICS: tuple[str, ...] = ("mean", "iqm", "median")


def _statistic(values: np.ndarray, name: str) -> float:
    """``mean``, ``iqm`` or ``median`` of the finite values; NaN when none."""
    kept = values[~np.isnan(values)]
    if not kept.size:
        return float("nan")
    if name == "iqm":
        return interquartile_mean(kept)
    return float(np.median(kept) if name == "median" else kept.mean())


def run_episodes(results: Results, run_ids: tuple[str, ...]) -> list[pd.DataFrame]:
    """The episodes of each run of ``run_ids`` (in episode order), one frame per run."""
    episodes = results.table("episodes")
    assert episodes is not None
    mine = episodes[episodes["run_id"].isin(run_ids)]
    if "episode" in mine:
        mine = mine.sort_values(["run_id", "episode"], kind="stable")
    by_run = dict(tuple(mine.groupby("run_id", sort=False)))
    return [by_run.get(run_id, mine.iloc[:0]) for run_id in run_ids]


def metric_matrix(frames: list[pd.DataFrame], metric: Metric) -> np.ndarray:
    """The (runs, episodes) matrix of the metric over the runs' episode frames."""
    return episode_matrix([_values(metric, frame) for frame in frames])


def seeds_of(results: Results, run_ids: tuple[str, ...]) -> int:
    """How many distinct training seeds the runs have."""
    runs = results.runs.set_index("run_id").loc[list(run_ids)]
    return int(runs[SEED].nunique()) if SEED in runs else len(run_ids)


def run_seeds(results: Results, run_ids: tuple[str, ...]) -> list[int]:
    """The training seed of each run (its position when the runs table has no seed)."""
    runs = results.runs.set_index("run_id").loc[list(run_ids)]
    return [int(seed) for seed in runs[SEED]] if SEED in runs else list(range(len(run_ids)))


EVALUATION_COLUMNS: tuple[str, ...] = ("effort_u2", "terminal_error", "success", "diverged")


def evaluated(results: Results) -> bool:
    """Whether the runs scored a controller on test episodes (policy and colearn kinds)."""
    episodes = results.table("episodes")
    return episodes is not None and all(c in episodes.columns for c in EVALUATION_COLUMNS)


def comparison_table(
    results: Results, by: list[str], *, resamples: int = RESAMPLES, seed: int = 0
) -> pd.DataFrame:
    """One row per group: the ``by`` columns and the columns of the module docstring."""
    if not evaluated(results):
        raise PhbenchError(
            f"{results.folder}: its runs evaluate no controller (no effort, error and success "
            "per test episode, as policy and colearn runs have)"
        )
    runs = results.runs.set_index("run_id")
    rows = []
    for stream, group in enumerate(groups(results, by)):
        status = runs.loc[list(group.run_ids), "status"]
        parts = run_episodes(results, group.run_ids)
        mine = pd.concat(parts, ignore_index=True)
        row: dict[str, object] = dict(zip(by, group.values, strict=True))
        row |= {
            "seeds": seeds_of(results, group.run_ids),
            "runs": len(group.run_ids),
            "failed_runs": int((status == "failed").sum()),
            "diverged_runs": int((status == "diverged").sum()),
            "episodes": len(mine),
            "diverged_episodes": int(mine["diverged"].sum()) if len(mine) else 0,
        }
        scored = [part for part in parts if len(part)]
        for metric in METRICS:
            matrix = metric_matrix(scored, metric)
            prefix = metric.name
            row[prefix if metric.rate else f"{prefix}_mean"] = _statistic(matrix.ravel(), "mean")
            row[f"{prefix}_lo"], row[f"{prefix}_hi"] = mean_interval(
                matrix, resamples=resamples, seed=seed, stream=stream
            )
            if not metric.rate:
                for name in STATISTICS[1:]:
                    row[f"{prefix}_{name}"] = _statistic(matrix.ravel(), name)
        reliable = reliability(parts, run_seeds(results, group.run_ids))
        row |= {
            "reliable_runs": reliable.reached,
            "reliability": reliable.rate,
            "reliability_lo": reliable.low,
            "reliability_hi": reliable.high,
            "seeds_below": " ".join(str(seed) for seed in reliable.below),
        }
        rows.append(row)
    return pd.DataFrame(rows)


def best_rows(
    values: pd.Series,
    lower_is_better: bool,
    digits: int = 4,
    eligible: set[int] | None = None,
) -> set[int]:
    """Row positions holding the best finite value at ``digits`` significant digits (the
    printed precision, so equal-looking values tie), among the ``eligible`` rows (default
    all), when at least two rows have a value and they are not all equal."""
    shown = [float(f"{value:.{digits}g}") for value in values.astype(float)]
    finite = [value for value in shown if math.isfinite(value)]
    if len(finite) < 2 or len(set(finite)) == 1:
        return set()
    allowed = set(range(len(shown))) if eligible is None else eligible
    candidates = [shown[i] for i in allowed if math.isfinite(shown[i])]
    if not candidates:
        return set()
    best = min(candidates) if lower_is_better else max(candidates)
    return {i for i in allowed if shown[i] == best}


SUCCESS_DIGITS = 3


def most_successful(table: pd.DataFrame) -> set[int] | None:
    """Row positions whose success rate is the highest (at the printed precision); None
    (every row) when the table has no success rate."""
    if "success_rate" not in table:
        return None
    shown = [float(f"{value:.{SUCCESS_DIGITS}g}") for value in table["success_rate"].astype(float)]
    finite = [value for value in shown if math.isfinite(value)]
    if not finite:
        return None
    return {i for i, value in enumerate(shown) if value == max(finite)}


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


@dataclass(frozen=True)
class Column:
    """A printed column: its ``key`` in the table, titles, cell text and how it compares
    (``lower``: lower is better; None: not compared)."""

    key: str
    title: str
    latex_title: str
    text: Cell
    lower: bool | None


#: The columns a ``--compact`` table keeps (with the grouping columns).
COMPACT: tuple[str, ...] = (
    "seeds",
    "effort_u2_mean",
    "effort_u2_iqm",
    "terminal_error_mean",
    "success_rate",
    "reliability",
)


def _columns(compact: bool = False) -> list[Column]:
    """The printed columns in order; only ``COMPACT`` ones when ``compact``."""
    ci, latex_ci = "[95 % CI]", r"[95\,\% CI]"
    columns = [
        Column(key, title, latex, lambda row, c=key: str(int(row[c])), None)
        for key, title, latex in COUNTS
    ]
    for metric in METRICS:
        mean = metric.name if metric.rate else f"{metric.name}_mean"

        def interval(row: pd.Series, m: Metric = metric, key: str = mean) -> str:
            return _interval(row[key], row[f"{m.name}_lo"], row[f"{m.name}_hi"], m.rate)

        suffix = "" if metric.rate else " mean"
        columns.append(
            Column(
                mean,
                f"{metric.markdown}{suffix} {ci}",
                f"{metric.latex}{suffix} {latex_ci}",
                interval,
                metric.lower_is_better,
            )
        )
        if not metric.rate:
            for name in STATISTICS[1:]:
                label = "IQM" if name == "iqm" else name
                columns.append(
                    Column(
                        f"{metric.name}_{name}",
                        f"{metric.markdown} {label}",
                        f"{metric.latex} {label}",
                        lambda row, c=f"{metric.name}_{name}": _number(row[c]),
                        True,
                    )
                )
    columns.append(
        Column(
            "reliability",
            f"seeds ≥ {100 * SUCCESS_LEVEL:.0f} % success {ci}",
            f"seeds $\\geq$ {100 * SUCCESS_LEVEL:.0f}\\,\\% success {latex_ci}",
            _reliability_cell,
            False,
        )
    )
    return [column for column in columns if not compact or column.key in COMPACT]


def _reliability_cell(row: pd.Series) -> str:
    """``2/3 [9.4, 99.2] %`` (runs reaching the success level, of the group's runs)."""
    return (
        f"{int(row['reliable_runs'])}/{int(row['runs'])} "
        f"[{100 * row['reliability_lo']:.1f}, {100 * row['reliability_hi']:.1f}] %"
    )


def table_cells(
    table: pd.DataFrame,
    by: list[str],
    bold: Callable[[str], str],
    latex: bool,
    compact: bool = False,
) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of text cells, LaTeX-escaped when ``latex``; best values ``bold``."""
    columns = _columns(compact)
    eligible = most_successful(table)
    best = {
        column.key: set()
        if column.lower is None
        else best_rows(table[column.key], column.lower, SUCCESS_DIGITS)
        if column.key == "success_rate"
        else best_rows(table[column.key], column.lower, 4, eligible)
        for column in columns
    }
    rows = []
    for position, (_, row) in enumerate(table.iterrows()):
        cells = [latex_escape(value_text(row[c])) if latex else value_text(row[c]) for c in by]
        for column in columns:
            cell = column.text(row)
            if latex:
                cell = cell.replace(" %", r"\,\%").replace("–", "--")
            cells.append(bold(cell) if position in best[column.key] else cell)
        rows.append(cells)
    header = [latex_escape(short_name(c)) if latex else short_name(c) for c in by]
    header += [column.latex_title if latex else column.title for column in columns]
    return header, rows


def caption(table: pd.DataFrame) -> str:
    """What stands behind the table's cells: seeds and episodes per group, and how the
    intervals were drawn (one seed: over the test episodes only)."""
    if table.empty:
        return "No groups."
    seeds = sorted({int(value) for value in table["seeds"]})
    scored = (table["runs"] - table["failed_runs"]).clip(lower=1)
    states = sorted({int(value) for value in table["episodes"] // scored})
    state_text = count_range(states)
    if seeds == [1]:
        return (
            f"1 training seed per group, scored on {state_text} test states: a smoke test, "
            "not a comparison; the 95 % intervals are over the test states only and carry no "
            "seed-to-seed spread."
        )
    single = (
        " A group of 1 seed is a smoke test: its intervals are over its test states only."
        if 1 in seeds
        else ""
    )
    return (
        f"{count_range(seeds)} training seeds per group (column seeds), each scored on the "
        f"same {state_text} test states; 95 % intervals by bootstrap over the seeds, then the "
        "test states. Bold: the best value among the groups with the highest success rate. "
        f"Seeds ≥ {100 * SUCCESS_LEVEL:.0f} % success: the runs whose own test states succeed "
        "that often, of the group's runs (a failed run never does), with the exact binomial "
        "95 % interval." + single
    )


def count_range(values: list[int]) -> str:
    """Sorted counts as text: ``3`` for one value, ``1 to 3`` for several."""
    return str(values[0]) if len(values) == 1 else f"{values[0]} to {values[-1]}"


def markdown_table(table: pd.DataFrame, by: list[str], compact: bool = False) -> str:
    """The table in Markdown (``compact``: the ``COMPACT`` columns), best values in bold,
    and its caption below."""
    header, rows = table_cells(table, by, lambda cell: f"**{cell}**", False, compact)
    align = ["---" if i < len(by) else "---:" for i in range(len(header))]
    lines = ["| " + " | ".join(cells) + " |" for cells in [header, align, *rows]]
    return "\n".join(lines) + "\n\n" + caption(table) + "\n"


def latex_table(table: pd.DataFrame, by: list[str]) -> str:
    """The table as a booktabs ``tabular``, best values in ``\\textbf``."""
    header, rows = table_cells(table, by, lambda cell: f"\\textbf{{{cell}}}", latex=True)
    return latex_tabular(header, rows, len(by))


def latex_tabular(header: list[str], rows: list[list[str]], left: int) -> str:
    """A booktabs ``tabular`` of escaped cells, the first ``left`` columns left-aligned."""
    spec = "l" * left + "r" * (len(header) - left)
    lines = [f"\\begin{{tabular}}{{{spec}}}", r"\toprule", " & ".join(header) + r" \\"]
    lines.append(r"\midrule")
    lines += [" & ".join(cells) + r" \\" for cells in rows]
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
