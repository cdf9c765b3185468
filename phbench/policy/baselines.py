"""Fair optimization of the low-dimensional gain baselines (``pd_plus``, ``eb_pbc``).

Gradient descent on two log-gains can stall in a poor basin, so the baselines get a grid
first: every (kp, kd) of a 12 x 10 log-spaced grid (the same value on every joint) is scored
by the policy cost L_u on one fixed set of 256 training initial states, and the best one is
refined per joint by the usual gradient training (``train_policy``). With a 4 x 3 grid
scored on one batch of 64, a dense 800-point grid on the test states found gains 5.6 %
cheaper than the refined ones at eta 1e-3 (torsional swing-up; docs/controllers.md).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from phbench.errors import PhbenchError
from phbench.policy.training import PolicyObjective
from phbench.seeds import stream
from phbench.simulate import sample_initial_states

#: Default grids, log-spaced (N m/rad and N m s/rad for torque inputs): 12 x 10 points.
KP_GRID: tuple[float, ...] = tuple(float(v) for v in np.geomspace(0.3, 100.0, 12))
KD_GRID: tuple[float, ...] = tuple(float(v) for v in np.geomspace(0.1, 30.0, 10))
#: Initial states every grid point is scored on (one fixed set, drawn like a training batch).
GRID_STATES = 256


def gain_tree(template: Any, kp: float, kd: float) -> Any:
    """Parameters shaped like ``template`` ({log_kp, log_kd}) with every gain kp or kd."""
    if set(template) != {"log_kp", "log_kd"}:
        raise PhbenchError("a gain grid needs a controller with parameters log_kp and log_kd")
    return {
        "log_kp": np.full_like(template["log_kp"], np.log(kp)),
        "log_kd": np.full_like(template["log_kd"], np.log(kd)),
    }


def grid_search(
    objective: PolicyObjective,
    template: Any,
    kp_grid: Sequence[float] = KP_GRID,
    kd_grid: Sequence[float] = KD_GRID,
) -> tuple[Any, list[dict[str, float]]]:
    """The best grid point's parameters and one row (kp, kd, loss) per grid point.

    Scored on ``GRID_STATES`` initial states from the training seed's ``gain_grid`` stream:
    more than a training batch, so that the choice is not decided by one batch's noise.
    The best point is the one of least finite L_u. When no point has a finite L_u (a
    learned model that leaves float range from some states at every gain), the points are
    scored by ``state_costs`` instead: the best point is the one with the most states of
    finite cost, then the least mean cost over them, the mean that is its row's ``loss``.
    """
    z0 = sample_initial_states(
        objective.ph, objective.task, GRID_STATES, stream(objective.settings.seed, "gain_grid")
    )
    points = list(itertools.product(kp_grid, kd_grid))
    rows = [
        {"kp": kp, "kd": kd, "loss": objective.evaluate(gain_tree(template, kp, kd), z0)}
        for kp, kd in points
    ]
    finite = [row for row in rows if np.isfinite(row["loss"])]
    if finite:
        best = min(finite, key=lambda row: row["loss"])
        return gain_tree(template, best["kp"], best["kd"]), rows
    rows = _rows_over_finite_states(objective, template, points, z0)
    kept = [row for row in rows if row["states"] > 0]
    if not kept:
        raise PhbenchError(
            f"every point of the gain grid gave a non-finite cost from every one of the "
            f"{GRID_STATES} grid states"
        )
    best = min(kept, key=lambda row: (-row["states"], row["loss"]))
    return gain_tree(template, best["kp"], best["kd"]), rows


def _rows_over_finite_states(
    objective: PolicyObjective,
    template: Any,
    points: Sequence[tuple[float, float]],
    z0: Any,
) -> list[dict[str, float]]:
    """One row (kp, kd, loss, states) per grid point: ``states`` the initial states of
    finite ``state_costs``, ``loss`` their mean cost (NaN where there is none)."""
    rows = []
    for kp, kd in points:
        costs = objective.evaluate_states(gain_tree(template, kp, kd), z0)
        kept = costs[np.isfinite(costs)]
        loss = float(kept.mean()) if kept.size else float("nan")
        rows.append({"kp": kp, "kd": kd, "loss": loss, "states": int(kept.size)})
    return rows
