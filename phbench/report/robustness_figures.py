"""The ``robustness`` figure: success against each plant parameter that was drawn.

Its data is the ``robust_episodes`` table (policy option ``robust_plants``): the policy of
every run scored over plants drawn from the system's distribution, one plant per test
state. One panel per drawn parameter: its range cut into ``BINS`` equal bins, and per group
the success rate of the episodes whose plant falls in each bin (pooled over the group's
runs and seeds) with the 95 % Wilson interval of a binomial proportion
(``scipy.stats.binomtest``). The figure shows *where* among the plants a controller fails;
the seed-level statistics stay with the report's tables.

Each panel's x axis names the parameter with the unit its system declares
(``Parameter.unit``, e.g. ``mass [kg]``); a parameter without a unit, or whose systems are
not installed or declare different units, is named bare. Every group's points are hollow
markers of its own shape (``phbench.report.style.looks``), so groups at the same success
rate stay visible.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from phbench.errors import PluginError
from phbench.registry import default_registry
from phbench.report.context import Context, Drawn
from phbench.report.data import Results
from phbench.report.style import COLUMN, figure, legend

#: Equal-width bins over each drawn parameter's range.
BINS = 8
PREFIX = "plant_"


def drawn_parameters(episodes: pd.DataFrame) -> list[str]:
    """The ``plant_NAME`` columns whose value varies across the episodes."""
    return [c for c in episodes.columns if c.startswith(PREFIX) and episodes[c].nunique() > 1]


def parameter_label(results: Results, episodes: pd.DataFrame, column: str) -> str:
    """The x label of the ``plant_NAME`` column: ``NAME [unit]`` in the unit that the
    systems of the episodes' runs declare for NAME, or ``NAME`` (see the module)."""
    name = column.removeprefix(PREFIX)
    runs = results.runs
    systems = runs.loc[runs["run_id"].isin(episodes["run_id"]), "system.name"].dropna().unique()
    units = set()
    for system in systems:
        try:
            declared = default_registry().info("system", str(system)).factory.parameters
        except PluginError:
            return name
        units.add(declared[name].unit if name in declared else "")
    unit = units.pop() if len(units) == 1 else ""
    return f"{name} [{unit}]" if unit else name


def binned_success(values: np.ndarray, success: np.ndarray, edges: np.ndarray) -> pd.DataFrame:
    """Per bin of ``edges`` with episodes: centre, episodes, success rate (%) and its 95 %
    Wilson interval (%)."""
    index = np.clip(np.digitize(values, edges[1:-1]), 0, len(edges) - 2)
    rows = []
    for k in range(len(edges) - 1):
        inside = success[index == k]
        if not len(inside):
            continue
        interval = binomtest(int(inside.sum()), len(inside)).proportion_ci(method="wilson")
        rows.append(
            {
                "centre": 0.5 * (edges[k] + edges[k + 1]),
                "episodes": len(inside),
                "rate": 100.0 * inside.mean(),
                "low": 100.0 * interval.low,
                "high": 100.0 * interval.high,
            }
        )
    return pd.DataFrame(rows)


def robustness(context: Context) -> list[Drawn]:
    episodes = context.results.table("robust_episodes")
    if episodes is None or not len(episodes):
        return []
    parameters = drawn_parameters(episodes)
    present = [g for g in context.groups if episodes["run_id"].isin(g.run_ids).any()]
    if not parameters:
        context.skip("no plant parameter varies over the drawn plants (none has a distribution)")
        return []
    if not present:
        return []
    fig, axes = figure(COLUMN * min(len(parameters), 3) / 1.5, 2.2 * -(-len(parameters) // 3),
                       rows=-(-len(parameters) // 3), columns=min(len(parameters), 3))  # fmt: skip
    for ax, column in zip(axes.flat, parameters, strict=False):
        values = episodes[column].to_numpy(dtype=float)
        edges = np.linspace(values.min(), values.max(), BINS + 1)
        for group in present:
            mine = episodes[episodes["run_id"].isin(group.run_ids)]
            bins = binned_success(
                mine[column].to_numpy(dtype=float), mine["success"].to_numpy(dtype=bool), edges
            )
            ax.errorbar(
                bins["centre"],
                bins["rate"],
                yerr=np.stack([bins["rate"] - bins["low"], bins["high"] - bins["rate"]]),
                capsize=2,
                label=group.label,
                **context.look(group).line(True),
            )
        ax.set_xlabel(parameter_label(context.results, episodes, column))
        ax.set_ylabel("success (%)")
        ax.set_ylim(-5, 105)
    for ax in axes.flat[len(parameters) :]:
        ax.set_visible(False)
    legend(axes.flat[0])
    plants = episodes.groupby("run_id").size()
    return [
        Drawn(
            "robustness",
            "Success against each drawn plant parameter",
            f"Each run's policy scored over {int(plants.median())} plants drawn from the "
            "system's distribution, one per test state (robust_episodes); episodes binned "
            f"by the parameter into {BINS} equal bins and pooled over each group's runs; bars: "
            "95 % Wilson interval of the success rate.",
            fig,
        )
    ]
