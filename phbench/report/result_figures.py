"""Figures of the compared numbers: distributions, sensitivity to a swept scalar, convergence.

- ``distributions``: box plots per group of the effort int |u|^2 dt and the terminal error
  |z_T - z*| of the test episodes that did not diverge (log axis when a panel spans more
  than a factor ``LOG_SPAN``); whiskers at 1.5 IQR, outliers as points.
- ``profiles``: performance profiles over runs: per group, the fraction of its runs whose
  test-state success rate is at least s, for s in [0, 1], and whose mean effort is at most
  e (log axis once the efforts span a decade; the reliable-evaluation literature's score
  distributions, per training seed).
- ``sensitivity``: for every numeric swept column but the seed, the success rate and the
  mean effort against its value (log axis when the values span a factor ``LOG_X_SPAN``),
  one line per group of the other grouping columns, with the 95 % bootstrap intervals of
  ``phbench.report.tables`` as error bars.
- ``front``: for every such column, the effort-accuracy front: per group of the other
  grouping columns (one colour per controller), one point per value of the column at the
  mean effort int |u|^2 dt (x) and mean terminal error |z_T - z*| (y) of the test episodes
  that did not diverge, both axes log, 95 % bootstrap intervals as bars in x and y, joined
  in the order of the values and labelled with them (``1e-3``).
- ``training``: per group, the policy on the true plant against optimizer steps (the
  ``convergence`` table of runs with option ``checkpoints``): mean effort over seeds with
  its 95 % interval over seeds as a band, and the success rate
  (``phbench.report.training.curve``).
- ``convergence``: per group, mean over its runs at each outer iteration of co-learning:
  the policy on the true plant (success rate, mean effort, mean terminal error, after the
  warm-up and each phi- or joint phase; ``iterations``) and the model's mean Err on the
  step-excited (solid) and closed-loop (dotted) record data (after the warm-up and each
  theta- or joint phase; ``model_error``).
- ``data_efficiency``: per group, the policy on the true plant (success rate, mean effort)
  against the true-plant trajectories its design model had been fitted to
  (``plant_trajectories`` of ``iterations``): the mean success rate and the median effort
  over the group's runs, a run whose test episodes diverged at a point left out of that
  median and counted (an x with the count): what the data buys each model class, which
  one diverged seed (effort up to 1e19) cannot flatten.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from phbench.report.context import Context, Drawn
from phbench.report.data import SEED, Group, groups, short_name
from phbench.report.reliability import SUCCESS_LEVEL, run_success_rate
from phbench.report.style import COLUMN, Look, figure, legend, legend_below, looks
from phbench.report.tables import comparison_table, evaluated, run_episodes

LOG_SPAN = 100.0
LOG_X_SPAN = 10.0
POLICY_PHASES = ("warmup", "phi", "joint")
MODEL_PHASES = ("warmup", "theta", "joint")


def _log_if_wide(ax: Any, values: np.ndarray, axis: str = "y", span: float = LOG_SPAN) -> None:
    """A log scale on ``axis`` when the positive values span more than a factor ``span``."""
    finite = values[np.isfinite(values)]
    if finite.size and finite.min() > 0 and finite.max() / finite.min() >= span:
        (ax.set_yscale if axis == "y" else ax.set_xscale)("log")


def distributions(context: Context) -> list[Drawn]:
    if not evaluated(context.results):
        return []
    episodes = context.results.table("episodes")
    kept = episodes[~episodes["diverged"].astype(bool)]
    present = [g for g in context.groups if kept["run_id"].isin(g.run_ids).any()]
    if not present:
        context.skip("every test episode diverged")
        return []
    fig, axes = figure(COLUMN, 2.6, columns=2)
    panels = (("effort_u2", r"effort $\int |u|^2 dt$"), ("terminal_error", r"$|z_T - z^*|$"))
    for ax, (column, label) in zip(axes[0], panels, strict=True):
        data = [kept.loc[kept["run_id"].isin(g.run_ids), column].to_numpy() for g in present]
        boxes = ax.boxplot(data, patch_artist=True, widths=0.6, flierprops={"markersize": 1.5})
        for patch, group in zip(boxes["boxes"], present, strict=True):
            patch.set_facecolor(context.look(group).colour)
            patch.set_alpha(0.6)
        for median in boxes["medians"]:
            median.set_color("black")
        ax.set_xticks(range(1, len(present) + 1), [g.label for g in present], rotation=30)
        ax.set_ylabel(label)
        _log_if_wide(ax, np.concatenate(data))
    return [
        Drawn(
            "distributions",
            "Effort and terminal error per group",
            "Test episodes on the true plant that did not diverge, all runs of each group "
            "(boxes: quartiles, line: median, whiskers: 1.5 IQR).",
            fig,
        )
    ]


def _run_scores(results: Any, group: Group) -> tuple[np.ndarray, np.ndarray]:
    """(success rate, mean effort) of each run of ``group`` over its test episodes; a failed
    run scores 0 and an infinite effort, the mean effort is over the episodes that did not
    diverge (infinite when every one did)."""
    frames = run_episodes(results, group.run_ids)
    success = np.array([run_success_rate(frame) for frame in frames])
    effort = np.full(len(frames), np.inf)
    for index, frame in enumerate(frames):
        kept = frame.loc[~frame["diverged"].astype(bool), "effort_u2"] if len(frame) else []
        if len(kept):
            effort[index] = float(np.mean(kept))
    return success, effort


def _profile(ax: Any, scores: np.ndarray, grid: np.ndarray, above: bool, **style: Any) -> None:
    """The fraction of ``scores`` >= each grid value (``above``) or <= it, as a step line."""
    if above:
        fraction = (scores[None, :] >= grid[:, None]).mean(axis=1)
    else:
        fraction = (scores[None, :] <= grid[:, None]).mean(axis=1)
    ax.step(grid, fraction, where="post", **style)


def profiles(context: Context) -> list[Drawn]:
    if not evaluated(context.results):
        return []
    scored = [(group, *_run_scores(context.results, group)) for group in context.groups]
    if not scored:
        return []
    fig, axes = figure(COLUMN, 2.6, columns=2)
    success_ax, effort_ax = axes[0]
    levels = np.linspace(0.0, 1.0, 201)
    finite = np.concatenate([effort[np.isfinite(effort)] for _, _, effort in scored])
    low, high = (finite.min(), finite.max()) if finite.size else (1.0, 10.0)
    wide = low > 0 and high / low >= LOG_X_SPAN  # a log axis once efforts span a decade
    efforts = np.geomspace(low, high, 201) if wide else np.linspace(0.0, high, 201)
    for group, success, effort in scored:
        style = context.look(group).line(label=f"{group.label} ({len(success)} runs)")
        _profile(success_ax, success, levels, True, **style)
        _profile(effort_ax, effort, efforts, False, **context.look(group).line())
    success_ax.axvline(SUCCESS_LEVEL, color="grey", linewidth=0.8, linestyle=":")
    success_ax.set_xlabel("test-state success rate s")
    success_ax.set_ylabel("fraction of runs with success >= s")
    effort_ax.set_xlabel(r"mean effort $\int |u|^2 dt$ e")
    effort_ax.set_ylabel("fraction of runs with effort <= e")
    if wide:
        effort_ax.set_xscale("log")
    for ax in (success_ax, effort_ax):
        ax.set_ylim(-0.03, 1.03)
    legend_below(fig, success_ax)
    return [
        Drawn(
            "profiles",
            "Performance profiles over runs",
            "Per group, the fraction of its runs (training seeds) whose test-state success rate "
            f"is at least s (dotted: the {100 * SUCCESS_LEVEL:.0f} % success level of the seed "
            "reliability), and whose mean effort over the test episodes that did not diverge "
            "is at most e; a failed run, or one whose every episode diverged, never counts. "
            "One failed seed moves a curve by one step instead of swamping a mean.",
            fig,
        )
    ]


def _swept_scalars(context: Context) -> list[str]:
    runs = context.results.runs
    found = []
    for column in context.results.swept:
        if column == SEED or not pd.api.types.is_numeric_dtype(runs[column]):
            continue
        if pd.api.types.is_bool_dtype(runs[column]) or runs[column].nunique() < 2:
            continue
        found.append(column)
    return found


Interval = tuple[str, str, str]
SUCCESS: Interval = ("success_rate", "success_rate_lo", "success_rate_hi")
EFFORT: Interval = ("effort_u2_mean", "effort_u2_lo", "effort_u2_hi")
ERROR: Interval = ("terminal_error_mean", "terminal_error_lo", "terminal_error_hi")
EFFORT_LABEL = r"mean effort $\int |u|^2 dt$"


def _interval(frame: pd.DataFrame, columns: Interval) -> tuple[np.ndarray, np.ndarray]:
    """(values, their distances to the low and high ends (2, n)) of ``columns`` (value,
    low, high) of ``frame``; a success rate in %."""
    scale = 100.0 if columns[0] == "success_rate" else 1.0
    mid, low, high = (scale * frame[column].to_numpy(dtype=float) for column in columns)
    return mid, np.nan_to_num(np.stack([mid - low, high - mid]))


def _errorbars(
    ax: Any, frame: pd.DataFrame, x: str | Interval, y: Interval, look: Look, **extra: Any
) -> None:
    """``y`` of ``frame`` against the column ``x``, or against the interval ``x`` with bars
    in both directions."""
    ys, yerr = _interval(frame, y)
    xs, xerr = (frame[x].to_numpy(), None) if isinstance(x, str) else _interval(frame, x)
    ax.errorbar(xs, ys, xerr=xerr, yerr=yerr, capsize=2, **look.line(True), **extra)


@dataclass(frozen=True)
class Sweep:
    """A swept scalar ``column``: the comparison ``table`` by it and the other grouping
    columns, and per group of those (label, look, its rows sorted by ``column``)."""

    column: str
    table: pd.DataFrame
    lines: list[tuple[str, Look, pd.DataFrame]]


def _sweeps(context: Context) -> list[Sweep]:
    """A ``Sweep`` per swept scalar (none without test episodes)."""
    results = context.results
    if not evaluated(results):
        if _swept_scalars(context):
            context.skip("needs test episodes (its runs evaluate no controller)")
        return []
    found: list[Sweep] = []
    for column in _swept_scalars(context):
        rest = [c for c in context.by if c != column]
        table = comparison_table(results, [*rest, column])
        lines = groups(results, rest)
        style = looks(lines)
        rows = []
        for line in lines:
            mine = table
            for name, value in zip(rest, line.values, strict=True):
                mine = mine[mine[name] == value]
            rows.append((line.label, style[line.label], mine.sort_values(column)))
        found.append(Sweep(column, table, rows))
    return found


def sensitivity(context: Context) -> list[Drawn]:
    drawn: list[Drawn] = []
    for sweep in _sweeps(context):
        column, table = sweep.column, sweep.table
        fig, axes = figure(COLUMN, 3.2, rows=2, sharex=True)
        for label, look, mine in sweep.lines:
            _errorbars(axes[0, 0], mine, column, SUCCESS, look, label=label)
            _errorbars(axes[1, 0], mine, column, EFFORT, look)
        axes[0, 0].set_ylabel("success [%]")
        axes[1, 0].set_ylabel(EFFORT_LABEL)
        axes[1, 0].set_xlabel(short_name(column))
        _log_if_wide(axes[1, 0], table["effort_u2_mean"].to_numpy(dtype=float))
        _log_if_wide(axes[1, 0], table[column].to_numpy(dtype=float), "x", LOG_X_SPAN)
        legend(axes[0, 0])
        drawn.append(
            Drawn(
                f"sensitivity-{short_name(column)}",
                f"Sensitivity to {short_name(column)}",
                f"Success rate and mean effort against {column}; bars: 95 % bootstrap "
                "intervals over runs and episodes.",
                fig,
            )
        )
    return drawn


def value_text(value: float) -> str:
    """A swept value in few characters: the shorter of ``0.1``, ``1e-3`` (``%.3g``)."""
    plain = f"{float(value):.3g}"
    mantissa, exponent = f"{float(value):.2e}".split("e")
    compact = f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
    return compact if len(compact) < len(plain) else plain


def front(context: Context) -> list[Drawn]:
    """Per swept scalar: mean terminal error against mean effort, one point per value."""
    drawn: list[Drawn] = []
    for sweep in _sweeps(context):
        name = short_name(sweep.column)
        fig, axes = figure(COLUMN, 2.6)
        ax = axes[0, 0]
        for label, look, mine in sweep.lines:
            _errorbars(ax, mine, EFFORT, ERROR, look, label=label)
            points = mine[[EFFORT[0], ERROR[0], sweep.column]].itertuples(index=False)
            for x, y, value in points:
                text = value_text(value)
                offset = {"xytext": (3, 3), "textcoords": "offset points"}
                ax.annotate(text, (x, y), fontsize=6, color=look.colour, **offset)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(EFFORT_LABEL)
        ax.set_ylabel(r"mean terminal error $|z_T - z^*|$")
        legend(ax)
        drawn.append(
            Drawn(
                f"front-{name}",
                f"Effort-accuracy front over {name}",
                "Mean terminal error against mean effort of the test episodes that did not "
                f"diverge, one point per value of {sweep.column} (labelled), joined in its "
                "order; bars: 95 % bootstrap intervals over runs and episodes.",
                fig,
            )
        )
    return drawn


def _mean_by_iteration(frame: pd.DataFrame, run_ids: tuple[str, ...], column: str) -> pd.Series:
    mine = frame[frame["run_id"].isin(run_ids)]
    return mine.groupby("iteration")[column].mean()


def _iterated(context: Context) -> list[Group]:
    iterations = context.results.table("iterations")
    if iterations is None or iterations["iteration"].max() < 1:
        return []
    return [g for g in context.groups if iterations["run_id"].isin(g.run_ids).any()]


def convergence(context: Context) -> list[Drawn]:
    present = _iterated(context)
    if not present:
        return []
    iterations = context.results.table("iterations")
    policy = iterations[iterations["phase"].isin(POLICY_PHASES)]
    errors = context.results.table("model_error")
    fig, axes = figure(COLUMN, 3.4, rows=2, columns=2, sharex=True)
    panels = (
        ("success_rate", "success [%]", 100.0),
        ("effort_u2", r"mean effort $\int |u|^2 dt$", 1.0),
        ("terminal_error", r"mean $|z_T - z^*|$", 1.0),
    )
    for ax, (column, label, scale) in zip(axes.ravel()[:3], panels, strict=True):
        for group in present:
            look = context.look(group)
            series = scale * _mean_by_iteration(policy, group.run_ids, column)
            ax.plot(series.index, series.to_numpy(), label=group.label, **look.line(True))
        ax.set_ylabel(label)
        _log_if_wide(ax, np.concatenate([line.get_ydata() for line in ax.lines]))
    ax = axes[1, 1]
    if errors is not None:
        model = errors[errors["phase"].isin(MODEL_PHASES)]
        for group in present:
            look = context.look(group)
            for distribution, linestyle in (("step", "-"), ("policy", ":")):
                series = _mean_by_iteration(
                    model[model["distribution"] == distribution], group.run_ids, "err_mean"
                )
                if len(series) and (series > 0).all():
                    style = look.line(True, linestyle=linestyle)
                    ax.plot(series.index, series.to_numpy(), **style)
        if ax.lines:
            ax.set_yscale("log")
    ax.set_ylabel("model mean Err")
    for ax in axes[1]:
        ax.set_xlabel("outer iteration")
    legend(axes[0, 0])
    return [
        Drawn(
            "convergence",
            "Co-learning convergence",
            "Means over each group's runs at every outer iteration (0: the warm-up): the "
            "policy on the true plant, and the model's mean Err(t) on step-excited (solid) "
            "and closed-loop (dotted) record trajectories.",
            fig,
        )
    ]


def _effort_medians(mine: pd.DataFrame) -> tuple[pd.Series, pd.Series]:
    """Per ``plant_trajectories``: the median effort over the runs whose test episodes did
    not diverge there (a diverged closed loop's effort, up to 1e19, is left out, not
    averaged in), and how many runs were left out."""
    effort = mine["effort_u2"].to_numpy(dtype=float)
    rates = mine["diverged_rate"] if "diverged_rate" in mine else pd.Series(0.0, mine.index)
    diverged = (rates.fillna(0.0).to_numpy(dtype=float) > 0) | ~np.isfinite(effort)
    medians = mine[~diverged].groupby("plant_trajectories")["effort_u2"].median()
    return medians, mine[diverged].groupby("plant_trajectories").size()


def _mark_left_out(ax: Any, medians: pd.Series, left_out: pd.Series, look: Look) -> None:
    """An x at each point where runs were left out, labelled with their count."""
    for x, count in left_out.items():
        y = medians.get(x, np.nan)
        if not np.isfinite(y):
            continue  # every run diverged there: no median to mark
        ax.plot([x], [y], linestyle="none", marker="x", color=look.colour)
        ax.annotate(str(int(count)), (x, y), textcoords="offset points", xytext=(3, 3))


def data_efficiency(context: Context) -> list[Drawn]:
    iterations = context.results.table("iterations")
    present = _iterated(context)
    if not present:
        return []
    if "plant_trajectories" not in iterations:
        context.skip("its iterations table has no plant_trajectories (an older version's runs)")
        return []
    policy = iterations[iterations["phase"].isin(POLICY_PHASES)]
    fig, axes = figure(COLUMN, 3.2, columns=2, sharex=True)
    success, effort = axes[0]
    for group in present:
        mine = policy[policy["run_id"].isin(group.run_ids)]
        look = context.look(group)
        rates = 100.0 * mine.groupby("plant_trajectories")["success_rate"].mean()
        success.plot(rates.index, rates.to_numpy(), label=group.label, **look.line(True))
        medians, left_out = _effort_medians(mine)
        effort.plot(medians.index, medians.to_numpy(), **look.line(True))
        _mark_left_out(effort, medians, left_out, look)
    success.set_ylabel("success [%]")
    effort.set_ylabel(r"median over runs of mean effort $\int |u|^2 dt$")
    for ax in axes[0]:
        ax.set_xlabel("true-plant trajectories")
    _log_if_wide(effort, np.concatenate([line.get_ydata() for line in effort.lines]))
    legend_below(fig, success)
    return [
        Drawn(
            "data_efficiency",
            "Data efficiency",
            "The policy on the true plant after the warm-up and each outer iteration, against "
            "the true-plant trajectories (step- and policy-excited) its design model had been "
            "fitted to: the mean success rate and the median effort over each group's runs. A "
            "run whose test episodes diverged at a point is left out of that point's median, "
            "marked x with the number left out.",
            fig,
        )
    ]


def training(context: Context) -> list[Drawn]:
    from phbench.report.training import curve

    table = context.results.table("convergence")
    if table is None:
        return []
    present = [g for g in context.groups if table["run_id"].isin(g.run_ids).any()]
    if not present:
        return []
    fig, axes = figure(COLUMN, 2.6, columns=2, sharex=True)
    for group in present:
        look = context.look(group)
        points = curve(context.results, group.run_ids)
        steps = points["step"].to_numpy()
        effort = axes[0, 0]
        effort.plot(steps, points["effort_u2"], label=group.label, **look.line(True))
        if points["effort_u2_lo"].notna().any():
            effort.fill_between(
                steps, points["effort_u2_lo"], points["effort_u2_hi"], color=look.colour, alpha=0.2
            )
        axes[0, 1].plot(steps, 100 * points["success_rate"], **look.line(True))
    axes[0, 0].set_ylabel(r"mean effort $\int |u|^2 dt$")
    _log_if_wide(axes[0, 0], np.concatenate([line.get_ydata() for line in axes[0, 0].lines]))
    axes[0, 1].set_ylabel("success [%]")
    for ax in axes[0]:
        ax.set_xlabel("policy optimizer step")
    legend(axes[0, 0])
    return [
        Drawn(
            "training",
            "Training length",
            "The policy on the true plant's test states at every checkpoint of its (last) "
            "policy optimization: mean over seeds of each run's mean effort (band: 95 % "
            "interval over seeds) and success rate.",
            fig,
        )
    ]
