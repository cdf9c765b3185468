"""Training-length convergence: the policy on the true plant against optimizer steps, over seeds.

Runs with the option ``checkpoints`` score their policy on the true plant's test states
every ``checkpoints`` optimizer steps (the ``convergence`` table; for co-learning runs, in
every phi-step). Per group of runs (``--by``), ``training_table`` takes the checkpoints of
the last policy optimization of each run (the final phi-step) and gives, per step, over the
group's seeds: the mean of the runs' mean effort int |u|^2 dt with a 95 % interval over
seeds (``scipy.stats.bootstrap``, percentile, over the per-seed means: one level, since
every seed's checkpoint is scored on the same test states), the mean terminal error and the
mean success rate.

Convergence rule (``stable_from``): the first checkpoint step from which every later
checkpoint's mean effort lies within ``EFFORT_TOLERANCE`` (5 %) of the final checkpoint's
and its mean success rate within ``SUCCESS_TOLERANCE`` (2 points). The step count is
``converged`` when that step is at most ``STABLE_FRACTION`` (80 %) of the steps, i.e. the
last fifth of training changed neither effort nor success by more than the tolerances;
otherwise ``not converged``. With a cosine-annealed learning rate the last steps take small
steps by design, so the rule is read together with the curve's earlier checkpoints.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from phbench.errors import PhbenchError
from phbench.report.data import SEED, Results, groups, short_name, value_text

EFFORT_TOLERANCE = 0.05
SUCCESS_TOLERANCE = 0.02
STABLE_FRACTION = 0.8
FRACTIONS: tuple[float, ...] = (0.25, 0.5, 0.8, 1.0)


def seed_interval(values: np.ndarray) -> tuple[float, float]:
    """95 % percentile bootstrap interval of the mean of per-seed values (NaN: < 2 seeds)."""
    from scipy.stats import bootstrap

    finite = values[np.isfinite(values)]
    if finite.size < 2:
        return float("nan"), float("nan")
    if np.all(finite == finite[0]):
        return float(finite[0]), float(finite[0])
    result = bootstrap((finite,), np.mean, n_resamples=1000, method="percentile", random_state=0)
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def _last_phase(frame: pd.DataFrame) -> pd.DataFrame:
    """Each run's checkpoints of its last policy optimization (highest iteration)."""
    last = frame.groupby("run_id")["iteration"].transform("max")
    return frame[frame["iteration"] == last]


def curve(results: Results, run_ids: tuple[str, ...]) -> pd.DataFrame:
    """Per checkpoint step over the runs: ``seeds``, ``effort_u2`` with ``_lo``/``_hi``,
    ``terminal_error``, ``success_rate``."""
    table = results.table("convergence")
    assert table is not None
    mine = _last_phase(table[table["run_id"].isin(run_ids)])
    rows = []
    for step, frame in mine.groupby("step", sort=True):
        effort = frame["effort_u2"].to_numpy(float)
        low, high = seed_interval(effort)
        rows.append(
            {
                "step": int(step),
                "seeds": int(frame["run_id"].nunique()),
                "effort_u2": float(np.nanmean(effort)),
                "effort_u2_lo": low,
                "effort_u2_hi": high,
                "terminal_error": float(frame["terminal_error"].mean()),
                "success_rate": float(frame["success_rate"].mean()),
            }
        )
    return pd.DataFrame(rows)


def stable_from(points: pd.DataFrame) -> int:
    """The first step from which effort and success stay within tolerance of the final
    checkpoint's (see the module)."""
    final = points.iloc[-1]
    effort_ok = (points["effort_u2"] - final["effort_u2"]).abs() <= EFFORT_TOLERANCE * abs(
        final["effort_u2"]
    )
    success_ok = (points["success_rate"] - final["success_rate"]).abs() <= SUCCESS_TOLERANCE
    within = (effort_ok & success_ok).to_numpy()
    first = len(within) - 1
    while first > 0 and within[first - 1]:
        first -= 1
    return int(points["step"].iloc[first])


def _at(points: pd.DataFrame, fraction: float) -> pd.Series:
    """The last checkpoint at or before ``fraction`` of the steps."""
    steps = points["step"].to_numpy()
    target = fraction * steps[-1]
    return points[points["step"] <= target + 1e-9].iloc[-1]


def training_table(results: Results, by: list[str]) -> pd.DataFrame:
    """One row per group with checkpoints: the ``by`` values, ``seeds``, ``steps``, effort
    and success at ``FRACTIONS`` of the steps, ``stable_from`` and ``verdict``."""
    if results.table("convergence") is None:
        raise PhbenchError(
            f"{results.folder}: no convergence table (run the sweep with option checkpoints)"
        )
    present = set(results.table("convergence")["run_id"])
    rows = []
    for group in groups(results, by):
        run_ids = tuple(run_id for run_id in group.run_ids if run_id in present)
        if not run_ids:
            continue
        points = curve(results, run_ids)
        row: dict[str, object] = dict(zip(by, group.values, strict=True))
        runs = results.runs.set_index("run_id").loc[list(run_ids)]
        row |= {"seeds": int(runs[SEED].nunique()), "steps": int(points["step"].iloc[-1])}
        for fraction in FRACTIONS:
            point = _at(points, fraction)
            tag = f"{round(100 * fraction)}"
            row |= {
                f"step_{tag}": int(point["step"]),
                f"effort_u2_{tag}": point["effort_u2"],
                f"effort_u2_{tag}_lo": point["effort_u2_lo"],
                f"effort_u2_{tag}_hi": point["effort_u2_hi"],
                f"success_rate_{tag}": point["success_rate"],
            }
        first = stable_from(points)
        row["stable_from"] = first
        row["verdict"] = "converged" if first <= STABLE_FRACTION * row["steps"] else "not converged"
        rows.append(row)
    return pd.DataFrame(rows)


def markdown_training(table: pd.DataFrame, by: list[str]) -> str:
    """The training-length table in Markdown and the rule below it."""
    header = [short_name(c) for c in by] + ["seeds", "steps"]
    header += [f"∫u² dt at {round(100 * f)} % of steps" for f in FRACTIONS]
    header += ["success at 80 % / 100 %", "stable from step", "verdict"]
    lines = [header, ["---"] * len(by) + ["---:"] * (len(header) - len(by) - 1) + ["---"]]
    for _, row in table.iterrows():
        cells = [value_text(row[c]) for c in by] + [str(row["seeds"]), str(row["steps"])]
        for fraction in FRACTIONS:
            tag = f"{round(100 * fraction)}"
            value, low, high = (row[f"effort_u2_{tag}{s}"] for s in ("", "_lo", "_hi"))
            interval = "" if np.isnan(low) else f" [{low:.4g}, {high:.4g}]"
            cells.append(f"{value:.4g}{interval}")
        cells.append(f"{100 * row['success_rate_80']:.1f} / {100 * row['success_rate_100']:.1f} %")
        cells += [str(row["stable_from"]), row["verdict"]]
        lines.append(cells)
    text = "\n".join("| " + " | ".join(cells) + " |" for cells in lines)
    rule = (
        "\n\nMean over seeds of each run's mean over the test states on the true plant; 95 % "
        "interval over seeds. Stable from: the first checkpoint from which effort stays within "
        f"{100 * EFFORT_TOLERANCE:.0f} % and success within {100 * SUCCESS_TOLERANCE:.0f} "
        "points of the final checkpoint; converged when that is at most "
        f"{100 * STABLE_FRACTION:.0f} % of the steps.\n"
    )
    return text + rule
