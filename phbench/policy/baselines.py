"""Fair optimization of the low-dimensional gain baselines (``pd_plus``, ``eb_pbc``).

Gradient descent on two log-gains can stall in a poor basin, so the baselines get a grid
first: every (kp, kd) of a log-spaced grid (the same value on every joint) is scored by the
policy cost L_u on one fixed set of training initial states, and the best one is refined
per joint by the usual gradient training (``train_policy``). With a 4 x 3 grid scored on one
batch of 64, a dense 800-point grid on the test states found gains 5.6 % cheaper than the
refined ones at eta 1e-3 (torsional swing-up; docs/controllers.md).

The grid follows the run (``grid_for_run``): min(256, 4 B) states for a training batch of B,
and the finest of the grids 12 x 10, 8 x 6, 6 x 5, 4 x 3 whose rollouts number at most
``GRID_BUDGET`` = 8 times the training's own (iters x B), at least the 4 x 3 one. A baseline
of 60 steps at batch 64 (the archive's) gets the full 12 x 10 grid on 256 states; a
smoke-test run of 5 steps at batch 16 gets 4 x 3 on 64 states, 40 times fewer rollouts.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from phbench.errors import PhbenchError
from phbench.policy.training import PolicyObjective
from phbench.seeds import stream
from phbench.simulate import sample_initial_states

#: Ranges of the log-spaced grids (N m/rad and N m s/rad for torque inputs).
KP_RANGE = (0.3, 100.0)
KD_RANGE = (0.1, 30.0)
#: (kp points, kd points) of the grids a run may get, finest first.
GRID_SHAPES: tuple[tuple[int, int], ...] = ((12, 10), (8, 6), (6, 5), (4, 3))
#: Most initial states a grid point is scored on (one fixed set, drawn like a batch), and
#: the states per training state of the batch below that.
GRID_STATES = 256
STATES_PER_BATCH_STATE = 4
#: Most grid rollouts (points x states) per training rollout (iters x batch).
GRID_BUDGET = 8


@dataclass(frozen=True)
class GainGrid:
    """The (kp, kd) points of a gain grid and the number of states each is scored on."""

    kp: tuple[float, ...]
    kd: tuple[float, ...]
    states: int

    @classmethod
    def shaped(cls, kp_points: int, kd_points: int, states: int) -> GainGrid:
        """Log-spaced points over ``KP_RANGE`` x ``KD_RANGE``."""
        kp = tuple(float(v) for v in np.geomspace(*KP_RANGE, kp_points))
        kd = tuple(float(v) for v in np.geomspace(*KD_RANGE, kd_points))
        return cls(kp, kd, states)


def grid_for_run(iters: int, batch: int) -> GainGrid:
    """The grid of a run that trains ``iters`` steps on batches of ``batch`` states (see
    the module): min(256, 4 batch) states, the finest shape within ``GRID_BUDGET``."""
    states = min(GRID_STATES, STATES_PER_BATCH_STATE * batch)
    budget = GRID_BUDGET * max(iters, 1) * batch
    fitting = [shape for shape in GRID_SHAPES if shape[0] * shape[1] * states <= budget]
    kp_points, kd_points = fitting[0] if fitting else GRID_SHAPES[-1]
    return GainGrid.shaped(kp_points, kd_points, states)


def gain_tree(template: Any, kp: float, kd: float) -> Any:
    """Parameters shaped like ``template`` ({log_kp, log_kd}) with every gain kp or kd."""
    if set(template) != {"log_kp", "log_kd"}:
        raise PhbenchError("a gain grid needs a controller with parameters log_kp and log_kd")
    return {
        "log_kp": np.full_like(template["log_kp"], np.log(kp)),
        "log_kd": np.full_like(template["log_kd"], np.log(kd)),
    }


def grid_search(
    objective: PolicyObjective, template: Any, grid: GainGrid
) -> tuple[Any, list[dict[str, float]]]:
    """The best grid point's parameters and one row (kp, kd, loss) per grid point.

    Scored on ``grid.states`` initial states from the training seed's ``gain_grid`` stream:
    more than a training batch, so that the choice is not decided by one batch's noise.
    The best point is the one of least finite L_u. When no point has a finite L_u (a
    learned model that leaves float range from some states at every gain), the points are
    scored by ``state_costs`` instead: the best point is the one with the most states of
    finite cost, then the least mean cost over them, the mean that is its row's ``loss``.
    """
    z0 = sample_initial_states(
        objective.ph, objective.task, grid.states, stream(objective.settings.seed, "gain_grid")
    )
    points = list(itertools.product(grid.kp, grid.kd))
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
            f"{grid.states} grid states"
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
