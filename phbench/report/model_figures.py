"""Figures of the design models that are not the plant (learned or perturbed).

- ``model_error``: Err(t) = ||z - z_hat|| / ||z + z_hat|| of each group's lowest-seed run
  (``rollout_error``: unforced rollouts from the test states), the mean as a line and the
  central 95 % of the rollouts as a band, log axis; the dotted vertical line is the length
  of the step-excited training trajectories (``step_horizon``) of learned models.
- ``model_fit``: 1-link plants: the design model's M^-1(q), V(q) and g(q) (solid, one
  colour per group) against the true plant's (dashed) over the task's q box
  (``model_components``, which runs store for a port-Hamiltonian design model on a 1-link
  plant only); a group whose design model is not the plant on a plant with n >= 2 is said
  to be skipped for its n (``Context.skip``).
"""

from __future__ import annotations

from phbench.report import landscape
from phbench.report.context import Context, Drawn, Truth, not_drawn_for, option
from phbench.report.data import rows_of
from phbench.report.style import COLUMN, TEXT, coordinate_label, figure, legend

COMPONENT_TITLES = {"mass_inv": "$M^{-1}(q)$", "potential": "$V(q)$ [J]", "input_matrix": "$g(q)$"}


def model_error(context: Context) -> list[Drawn]:
    results = context.results
    pairs = context.representatives("rollout_error")
    if not pairs:
        return []
    fig, axes = figure(COLUMN, 2.4)
    ax = axes[0, 0]
    horizons = set()
    for group, run in pairs:
        rows = rows_of(results, "rollout_error", run)
        rows = rows[rows["err_mean"] > 0]
        look = context.look(group)
        t = rows["t"].to_numpy()
        ax.plot(t, rows["err_mean"], label=group.label, **look.line())
        ax.fill_between(
            t,
            rows["err_lo"].clip(lower=1e-16),
            rows["err_hi"],
            color=look.colour,
            alpha=0.2,
            linewidth=0,
        )
        if option(results, run, "paradigm") == "learned":
            horizons.add(float(option(results, run, "step_horizon")))
    for horizon in sorted(horizons):
        ax.axvline(horizon, color="black", linestyle=":", linewidth=0.8, label="training horizon")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"Err(t) $= |z - \hat z| / |z + \hat z|$")
    legend(ax)
    return [
        Drawn(
            "model_error",
            "Model relative error Err(t)",
            "Unforced rollouts of the design model against the true plant from the test "
            "states (line: mean, band: central 95 % of the rollouts); dotted: the length of "
            "the training trajectories.",
            fig,
        )
    ]


def _skip_multi_link(context: Context) -> None:
    """Say why each group whose design model is not the plant (``rollout_error``) has no
    ``model_components``, when the cause is its plant's n > 1."""
    results = context.results
    for _, run in context.representatives("rollout_error"):
        if not rows_of(results, "model_components", run).empty:
            continue
        row = results.row(run)
        n = landscape.plant_of(row).n
        if n != 1:
            context.skip(not_drawn_for(str(row["system.name"]), n, "n = 1 degree of freedom"))


def model_fit(context: Context) -> list[Drawn]:
    results = context.results
    _skip_multi_link(context)
    pairs = context.representatives("model_components")
    if not pairs:
        return []
    fig, axes = figure(TEXT, 2.2, columns=len(COMPONENT_TITLES))
    truth = Truth()
    for group, run in pairs:
        rows = rows_of(results, "model_components", run)
        look = context.look(group)
        for ax, (component, title) in zip(axes[0], COMPONENT_TITLES.items(), strict=True):
            part = rows[rows["component"] == component].sort_values("q1")
            q = part["q1"].to_numpy()
            truth.plot(ax, q, part["true"].to_numpy(), "true")
            ax.plot(q, part["model"].to_numpy(), label=group.label, **look.line())
            ax.set_title(title)
            ax.set_xlabel(coordinate_label(landscape.plant_of(results.row(run)).system, 0))
    legend(axes[0, 0])
    return [
        Drawn(
            "model_fit",
            "Learned against true M^-1, V and g",
            "The design model of each group's lowest-seed run (solid) and the true plant "
            "(dashed) over the task's q box.",
            fig,
        )
    ]
