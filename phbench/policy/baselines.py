"""Fair optimization of the low-dimensional gain baselines (``pd_plus``, ``eb_pbc``).

Gradient descent on two log-gains can stall in a poor basin, so the baselines get a coarse
grid first: every (kp, kd) of the grid (the same value on every joint) is scored by the
policy cost L_u on one fixed batch of training initial states, and the best one is refined
per joint by the usual gradient training (``train_policy``).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from phbench.errors import PhbenchError
from phbench.policy.training import PolicyObjective

#: Default coarse grids (N m/rad and N m s/rad for torque inputs).
KP_GRID: tuple[float, ...] = (1.0, 3.0, 10.0, 30.0)
KD_GRID: tuple[float, ...] = (0.5, 2.0, 8.0)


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

    Scored on the initial states of iteration 0 (seed ``settings.seed``).
    """
    z0 = objective.initial_states(0)
    rows = [
        {"kp": kp, "kd": kd, "loss": objective.evaluate(gain_tree(template, kp, kd), z0)}
        for kp, kd in itertools.product(kp_grid, kd_grid)
    ]
    finite = [row for row in rows if np.isfinite(row["loss"])]
    if not finite:
        raise PhbenchError("every point of the gain grid gave a non-finite cost")
    best = min(finite, key=lambda row: row["loss"])
    return gain_tree(template, best["kp"], best["kd"]), rows
