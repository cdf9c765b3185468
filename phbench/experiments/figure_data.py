"""What the report figures need beyond the comparison tables, saved by ``policy`` and ``colearn``.

Four small tables per run (tidy DataFrames; the store adds ``run_id``), tens of kB in all:

- ``trajectories``: the closed loop of the first ``count`` test episodes (the initial states
  of the first rows of ``episodes``) saved every ``TRAJECTORY_DT`` s (the nearest multiple of
  the evaluation step): ``model`` (``true``: the TRUE plant under the controller computed on
  its design model, as in the evaluation; ``design``: the design model itself under the
  same controller, only when it is not the plant), ``episode``, ``t`` (s), ``q1..qn``
  (rad), ``p1..pn`` (kg m^2/s for rotational joints); float32 states.
- ``parameters``: the final controller parameters, one row per array of the tree:
  ``component`` (``policy``), ``key`` (its path, e.g. ``potential/0/w``; ``phbench.nn``),
  ``shape`` (a JSON list) and ``values`` (the array flattened in C order, float64).
  ``parameter_tree(rows)`` rebuilds the numpy tree.
- ``rollout_error`` (only when the design model is not the plant): the design model's
  prediction error over t, unforced rollouts from the test initial states on the plant and
  on the model (``phbench.models.evaluation``): ``t`` (s), ``err_mean``, ``err_lo``,
  ``err_hi`` (Err(t) = ||z - z_hat|| / ||z + z_hat||, mean and 2.5 % / 97.5 % quantiles over
  the rollouts) and the same for ``plain`` (||z - z_hat|| / ||z||).
- ``model_components`` (only for a pH design model that is not the plant, n = m = 1): the
  design model against the truth on ``GRID_POINTS`` values of q over the task's q box:
  ``component`` (``mass_inv``, ``potential``, ``input_matrix``), ``q1`` (rad), ``true``
  and ``model`` (M^-1 in 1/(kg m^2), V in J, g dimensionless for a torque input).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from phbench.backend import time_grid
from phbench.controller import Controller
from phbench.core import PortHamiltonian
from phbench.models.evaluation import (
    components,
    relative_errors,
    rollout_error_table,
    rollouts,
)
from phbench.nn import flatten_tree, unflatten_tree
from phbench.policy.evaluation import closed_loop_states
from phbench.seeds import TEST_SEED
from phbench.simulate import sample_initial_states
from phbench.system import Task

TRAJECTORY_DT = 0.05
GRID_POINTS = 101
COMPONENTS: tuple[str, ...] = ("mass_inv", "potential", "input_matrix")


@dataclass(frozen=True)
class FigureSettings:
    """Attributes:
    count: test episodes whose trajectories are saved (0: none).
    test: test initial states (seed ``TEST_SEED``), as in the evaluation.
    horizon, dt: the evaluation horizon and rk4 step (s).
    """

    count: int = 16
    test: int = 200
    horizon: float = 5.0
    dt: float = 0.02


def trajectory_rows(model: str, ts: np.ndarray, states: np.ndarray) -> pd.DataFrame:
    """Long table of states (T, B, 2n) at times ts (T,): one row per episode and time."""
    steps, count, width = states.shape
    n = width // 2
    columns: dict[str, Any] = {
        "model": model,
        "episode": np.repeat(np.arange(count), steps),
        "t": np.tile(ts, count),
    }
    flat = states.transpose(1, 0, 2).reshape(count * steps, width).astype(np.float32)
    for i in range(n):
        columns[f"q{i + 1}"] = flat[:, i]
    for i in range(n):
        columns[f"p{i + 1}"] = flat[:, n + i]
    return pd.DataFrame(columns)


def trajectory_table(
    controller: Controller,
    params: Any,
    plant: PortHamiltonian,
    design: PortHamiltonian | None,
    task: Task,
    settings: FigureSettings,
) -> pd.DataFrame:
    """The ``trajectories`` table (see the module); ``design`` None: the plant itself."""
    ts = time_grid(settings.horizon, settings.dt)
    stride = max(1, round(TRAJECTORY_DT / settings.dt))
    count = min(settings.count, settings.test)
    z0 = sample_initial_states(plant, task, settings.test, TEST_SEED)[:count]
    models = {"true": (plant, design or plant)}
    if design is not None:
        models["design"] = (design, design)
    frames = [
        trajectory_rows(
            name,
            ts[::stride],
            closed_loop_states(controller, params, *pair, task, z0, ts)[::stride],
        )
        for name, pair in models.items()
    ]
    return pd.concat(frames, ignore_index=True)


def parameter_table(params: Any, component: str = "policy") -> pd.DataFrame:
    """The ``parameters`` rows of a numpy tree (see the module)."""
    flat = flatten_tree(params)
    return pd.DataFrame(
        {
            "component": component,
            "key": list(flat),
            "shape": [json.dumps(list(np.shape(value))) for value in flat.values()],
            "values": [np.asarray(value, dtype=float).ravel() for value in flat.values()],
        }
    )


def parameter_tree(rows: pd.DataFrame) -> dict[str, Any]:
    """The numpy tree of ``parameters`` rows of one run and component."""
    flat = {
        key: np.array(values, dtype=float).reshape(json.loads(shape))
        for key, shape, values in zip(rows["key"], rows["shape"], rows["values"], strict=True)
    }
    return unflatten_tree(flat)


def rollout_error(
    plant: PortHamiltonian, design: PortHamiltonian, task: Task, settings: FigureSettings
) -> pd.DataFrame:
    """The ``rollout_error`` table: the design model's Err(t) over the test initial states."""
    z0 = sample_initial_states(plant, task, settings.test, TEST_SEED)
    with plant.backend.no_graph():
        ts, truth, guess = rollouts(
            plant, design, plant.backend.to_numpy(z0), settings.horizon, settings.dt, "momentum"
        )
    periodic = tuple(getattr(plant.system, "periodic", (False,) * plant.n))
    err, plain = relative_errors(truth, guess, periodic)
    return rollout_error_table(ts, err, plain)


def component_table(plant: PortHamiltonian, design: PortHamiltonian, task: Task) -> pd.DataFrame:
    """The ``model_components`` table of a 1-link plant (see the module)."""
    low, high = task.q_extent()
    q = np.linspace(low[0], high[0], GRID_POINTS)[:, None]
    with plant.backend.no_graph():
        truth, model = components(plant, q), components(design, q)
    frames = [
        pd.DataFrame(
            {
                "component": name,
                "q1": q[:, 0],
                "true": truth[name].reshape(GRID_POINTS),
                "model": model[name].reshape(GRID_POINTS),
            }
        )
        for name in COMPONENTS
    ]
    return pd.concat(frames, ignore_index=True)


def figure_tables(
    controller: Controller,
    params: Any,
    plant: PortHamiltonian,
    design: PortHamiltonian | None,
    task: Task,
    settings: FigureSettings,
) -> dict[str, pd.DataFrame]:
    """Every table of the module for one run; ``design`` None when it is the plant."""
    tables = {"parameters": parameter_table(params)}
    if settings.count > 0:
        tables["trajectories"] = trajectory_table(controller, params, plant, design, task, settings)
    if design is not None:
        tables["rollout_error"] = rollout_error(plant, design, task, settings)
        if plant.n == 1 and plant.m == 1 and design.structure == "port_hamiltonian":
            tables["model_components"] = component_table(plant, design, task)
    return tables
