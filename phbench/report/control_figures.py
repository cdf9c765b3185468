"""Figures of the controllers: phase portraits, shaped potentials, injected damping.

- ``phase_portraits``: per group, the closed-loop (q_i, p_i) of the saved test episodes
  (``trajectories``) on the true plant and, beside it, on the design model when that is
  not the plant, on the same axes limits; one row per joint, for any n; start points
  dotted, the target z* a star. q_i is in its system's unit, p_i in the unit q_i's implies
  (``phbench.report.style.momentum_label``: N m s for an angle, kg m/s for a length).
- ``shaped_potentials``: 1-link plants: V(q), V*(q) and V + V* = H_d(q, 0) over the task's
  q box, every group on one plot per system; 2-link: per group, V, V* and V + V* over
  (q1, q2) as filled contours. The target q* is marked. A plant with n >= 3 is skipped,
  and said to be (``Context.skip``): a grid over its q has too many dimensions to draw.
- ``damping_snapshots``: per group whose controller injects a learned damping (``oes``),
  K*(t, q, qdot) over the task's (q, qdot) box at t = 0, T/3, 2T/3, T (T the evaluation
  horizon); for two links, K*_11 over (q1, qdot1) with joint 2 at its target and at rest.
  A plant with n >= 3 is skipped, and said to be.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench.report import landscape
from phbench.report.context import Context, Drawn, Truth, not_drawn_for, option
from phbench.report.data import rows_of
from phbench.report.style import (
    COLUMN,
    TEXT,
    coordinate_label,
    figure,
    legend,
    momentum_label,
)

DESIGN_TITLES = {"learned": "learned model", "perturbed": "perturbed model"}
#: the most degrees of freedom of a plant whose potential or damping is drawn over a grid
GRID_DOF = 2
GRID_LIMIT = f"n <= {GRID_DOF} degrees of freedom"
POTENTIAL_POINTS = 201
CONTOUR_POINTS = 61
DAMPING_POINTS = (81, 61)
SNAPSHOTS = 4


def _target(ax: Any, q: float, p: float = 0.0, colour: str = "black") -> None:
    ax.plot([q], [p], marker="*", color=colour, markersize=6, linestyle="none", zorder=5)


def phase_portraits(context: Context) -> list[Drawn]:
    results, drawn = context.results, []
    for group, run in context.representatives("trajectories"):
        rows = rows_of(results, "trajectories", run)
        if "model" not in rows.columns:  # the simulate kind's open-loop table
            continue
        models = [name for name in ("true", "design") if name in set(rows["model"])]
        plant = landscape.plant_of(results.row(run))
        n, target = plant.n, landscape.task_of(results.row(run), plant).target_q
        look = context.look(group)
        shared = {"sharex": "row", "sharey": "row"}
        fig, axes = figure(COLUMN, 0.4 + 1.9 * n, rows=n, columns=len(models), **shared)
        for j, model in enumerate(models):
            title = "true plant" if model == "true" else "design model"
            if model == "design":
                title = DESIGN_TITLES.get(str(option(results, run, "paradigm")), title)
            for i in range(n):
                ax = axes[i, j]
                for _, episode in rows[rows["model"] == model].groupby("episode"):
                    q, p = episode[f"q{i + 1}"], episode[f"p{i + 1}"]
                    ax.plot(q, p, color=look.colour, linewidth=0.6, alpha=0.7)
                    ax.plot(q.iloc[:1], p.iloc[:1], "o", color=look.colour, markersize=1.5)
                _target(ax, target[i])
                ax.set_xlabel(coordinate_label(plant.system, i))
                ax.set_ylabel(momentum_label(plant.system, i))
                ax.set_title(title if n == 1 else f"{title}, joint {i + 1}")
        count = rows["episode"].nunique()
        drawn.append(
            Drawn(
                f"phase-{group.label}",
                f"Phase portraits: {group.label}",
                f"Closed-loop (q, p) of {count} test episodes of run {run} over the evaluation "
                "horizon (dots: starts, star: the target).",
                fig,
            )
        )
    return drawn


def _passive_runs(context: Context) -> list[tuple[Any, str]]:
    found = []
    for group, run in context.representatives("parameters"):
        if (
            landscape.has_controller(context.results, run)
            and landscape.controller_of(context.results.row(run)).passive
        ):
            found.append((group, run))
    return found


def _potential_1link(context: Context, pairs: list[tuple[Any, str]], system: str) -> Drawn:
    results = context.results
    fig, axes = figure(COLUMN, 2.5)
    ax, truth = axes[0, 0], Truth()
    first = results.row(pairs[0][1])
    plant = landscape.plant_of(first)
    task = landscape.task_of(first, plant)
    low, high = task.q_extent()
    q = np.linspace(low[0], high[0], POTENTIAL_POINTS)
    for group, run in pairs:
        values = landscape.shaped_potential(results, run, q[:, None])
        look = context.look(group)
        truth.plot(ax, q, values["V"], "V (natural)")
        ax.plot(q, values["V_star"], color=look.colour, linestyle=":", linewidth=0.8)
        ax.plot(q, values["V_d"], label=group.label, **look.line())
    _target(ax, task.target_q[0], 0.0)
    ax.plot([], [], color="grey", linestyle=":", linewidth=0.8, label="V* (added)")
    ax.plot([], [], color="grey", label="V + V*")
    ax.set_xlabel(coordinate_label(plant.system, 0))
    ax.set_ylabel("potential [J]")
    legend(ax)
    return Drawn(
        f"potential-{system}",
        f"Shaped potential: {system}",
        "Natural potential V (dashed), added potential V* (dotted) and the closed loop's "
        "V + V* = H_d(q, 0) (solid) of each group's lowest-seed run; star: the target q*.",
        fig,
    )


def _potential_2link(context: Context, group: Any, run: str) -> Drawn:
    row = context.results.row(run)
    plant = landscape.plant_of(row)
    task = landscape.task_of(row, plant)
    low, high = task.q_extent()
    q1, q2 = np.meshgrid(*(np.linspace(low[i], high[i], CONTOUR_POINTS) for i in (0, 1)))
    q = np.stack([q1.ravel(), q2.ravel()], axis=-1)
    values = landscape.shaped_potential(context.results, run, q)
    fig, axes = figure(TEXT, 2.3, columns=3)
    titles = {"V": "V (natural)", "V_star": "V* (added)", "V_d": "V + V*"}
    for ax, (key, title) in zip(axes[0], titles.items(), strict=True):
        image = ax.contourf(q1, q2, values[key].reshape(q1.shape), levels=20, cmap="viridis")
        fig.colorbar(image, ax=ax, label="[J]")
        _target(ax, task.target_q[0], task.target_q[1], colour="white")
        ax.set_title(title)
        ax.set_xlabel(coordinate_label(plant.system, 0))
        ax.set_ylabel(coordinate_label(plant.system, 1))
    return Drawn(
        f"potential-{group.label}",
        f"Shaped potential: {group.label}",
        f"V, V* and V + V* over (q1, q2) of run {run}; star: the target q*.",
        fig,
    )


def shaped_potentials(context: Context) -> list[Drawn]:
    by_system: dict[tuple[str, int], list[tuple[Any, str]]] = {}
    for group, run in _passive_runs(context):
        row = context.results.row(run)
        n = landscape.plant_of(row).n
        by_system.setdefault((str(row["system.name"]), n), []).append((group, run))
    drawn = []
    for (system, n), pairs in by_system.items():
        if n == 1:
            drawn.append(_potential_1link(context, pairs, system))
        elif n == GRID_DOF:
            drawn += [_potential_2link(context, group, run) for group, run in pairs]
        else:
            context.skip(not_drawn_for(system, n, GRID_LIMIT))
    return drawn


def damping_snapshots(context: Context) -> list[Drawn]:
    results, drawn = context.results, []
    for group, run in context.representatives("parameters"):
        if not landscape.injects_damping(results, run):
            continue
        row = results.row(run)
        plant = landscape.plant_of(row)
        if plant.n > GRID_DOF:
            context.skip(not_drawn_for(str(row["system.name"]), plant.n, GRID_LIMIT))
            continue
        task = landscape.task_of(row, plant)
        horizon = float(option(results, run, "eval_horizon", 5.0))
        (q_low, q_high), (v_low, v_high) = task.q_extent(), task.qdot_extent()
        q_axis = np.linspace(q_low[0], q_high[0], DAMPING_POINTS[0])
        v_axis = np.linspace(v_low[0], v_high[0], DAMPING_POINTS[1])
        grid_q, grid_v = np.meshgrid(q_axis, v_axis)
        q = np.tile(np.asarray(task.target_q, dtype=float), (grid_q.size, 1))
        qdot = np.zeros_like(q)
        q[:, 0], qdot[:, 0] = grid_q.ravel(), grid_v.ravel()
        times = np.linspace(0.0, horizon, SNAPSHOTS)
        gains = landscape.damping_gains(results, run, times, q, qdot)[:, :, 0]
        low, high = gains.min(), gains.max()
        fig, axes = figure(TEXT, 2.0, columns=SNAPSHOTS)
        for ax, t, values in zip(axes[0], times, gains, strict=True):
            image = ax.imshow(
                values.reshape(grid_q.shape),
                extent=(q_axis[0], q_axis[-1], v_axis[0], v_axis[-1]),
                origin="lower",
                aspect="auto",
                vmin=low,
                vmax=high,
                cmap="viridis",
            )
            _target(ax, task.target_q[0], 0.0, colour="white")
            ax.set_title(f"t = {t:.2g} s")
            ax.set_xlabel(coordinate_label(plant.system, 0))
        axes[0, 0].set_ylabel(coordinate_label(plant.system, 0, rate=True))
        fig.colorbar(image, ax=list(axes[0]), label="$K^*$")
        drawn.append(
            Drawn(
                f"damping-{group.label}",
                f"Learned damping K*(t, q, qdot): {group.label}",
                f"Injected damping of run {run} at {SNAPSHOTS} times over the evaluation "
                "horizon"
                + (", joint 1 (joint 2 at its target, at rest)" if plant.n > 1 else "")
                + "; star: the target.",
                fig,
            )
        )
    return drawn
