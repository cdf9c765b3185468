"""A run's controller and plant rebuilt from the store, evaluated on grids of states.

The plant is the run's TRUE system (``system.name`` and ``system.parameters.*`` of its
``runs`` row) and the task its ``task``; the controller comes from the registry with the
run's ``hidden``, ``kappa`` and ``damping`` options and its stored final parameters (the
``parameters`` table, ``phbench.experiments.figure_data``). Everything is evaluated on the
reference backend (``Registry.reference_backend``) in float64 without autodiff graphs.

- ``shaped_potential``: the natural potential V(q) of the plant, the closed loop's potential
  V_d(q) = H_d(q, p = 0) (the controller's desired energy at rest) and the added potential
  V* = V_d - V, in J. For ``oes`` V* is its network; for the gain controllers V_d is the
  quadratic 1/2 (q - q*)^T Kp (q - q*) that replaces V.
- ``damping_gains``: K*(t, z), the injected damping of a controller that has one (``oes``:
  ``damping_gains``), at z = (q, M(q) qdot) of the plant.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pandas as pd

from phbench.controller import Controller, ControllerSettings
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.experiments.figure_data import parameter_tree
from phbench.nn import flatten_tree, tree_map
from phbench.registry import default_registry
from phbench.report.data import CONTROLLER, Results, rows_of
from phbench.system import Task

PARAMETERS = "system.parameters."
OPTIONS = "experiment.options."


def plant_of(row: pd.Series) -> PortHamiltonian:
    """The run's true plant on the reference backend (float64, CPU)."""
    registry = default_registry()
    parameters = {
        key.removeprefix(PARAMETERS): float(value)
        for key, value in row.items()
        if str(key).startswith(PARAMETERS) and pd.notna(value)
    }
    system = registry.system(str(row["system.name"]), **parameters)
    return PortHamiltonian(system, registry.reference_backend())


def task_of(row: pd.Series, plant: PortHamiltonian) -> Task:
    return plant.system.task(str(row["task"]))


def controller_of(row: pd.Series) -> Controller:
    """The run's controller plugin with its architecture options."""
    factory = default_registry().info("controller", str(row[CONTROLLER])).factory
    settings = ControllerSettings(
        hidden=int(row[f"{OPTIONS}hidden"]),
        kappa=float(row[f"{OPTIONS}kappa"]),
        damping=str(row[f"{OPTIONS}damping"]),
        time_horizon=float(row[f"{OPTIONS}horizon"]),
    )
    return factory(settings)


def has_controller(results: Results, run_id: str) -> bool:
    """Whether the run's spec names a controller and the run stored its parameters."""
    return CONTROLLER in results.runs and not rows_of(results, "parameters", run_id).empty


def policy(results: Results, run_id: str) -> tuple[Controller, Any, PortHamiltonian, Task]:
    """(controller, backend parameters, plant, task) of one run.

    Raises ``PhbenchError`` when the stored parameters do not have the arrays (keys and
    shapes) that the controller as installed now creates, e.g. a run of an older version.
    """
    row = results.row(run_id)
    rows = rows_of(results, "parameters", run_id)
    rows = rows[rows["component"] == "policy"]
    plant, controller = plant_of(row), controller_of(row)
    task = task_of(row, plant)
    fresh = flatten_tree(controller.init_params(np.random.default_rng(0), plant, task))
    expected = {key: list(np.shape(value)) for key, value in fresh.items()}
    stored = {key: json.loads(shape) for key, shape in zip(rows["key"], rows["shape"], strict=True)}
    if stored != expected:
        raise PhbenchError(
            f"run {run_id}: its stored parameters do not fit the installed "
            f"{controller.name!r} controller (rerun the sweep)"
        )
    params = tree_map(plant.backend.asarray, parameter_tree(rows))
    return controller, params, plant, task


def shaped_potential(results: Results, run_id: str, q: np.ndarray) -> dict[str, np.ndarray]:
    """``V``, ``V_star`` and ``V_d`` (J), each (G,), at configurations q (G, n)."""
    controller, params, plant, task = policy(results, run_id)
    backend = plant.backend
    points = backend.asarray(q)
    rest = plant.xp.concat([points, plant.xp.zeros_like(points)], axis=-1)
    with backend.no_graph():
        natural = backend.to_numpy(plant.system.potential(plant.xp, points))
        shaped = backend.to_numpy(controller.desired_energy(rest, params, plant, task))
    return {"V": natural, "V_star": shaped - natural, "V_d": shaped}


def damping_gains(
    results: Results, run_id: str, times: np.ndarray, q: np.ndarray, qdot: np.ndarray
) -> np.ndarray:
    """The diagonal of K*(t, q, qdot), (len(times), G, m), at times (s) and configurations
    and velocities (G, n)."""
    controller, params, plant, _ = policy(results, run_id)
    backend = plant.backend
    gains = controller.damping_gains  # type: ignore[attr-defined]
    with backend.no_graph():
        z = plant.state(backend.asarray(q), backend.asarray(qdot))
        return np.stack([backend.to_numpy(gains(float(t), z, params, plant)) for t in times])


def injects_damping(results: Results, run_id: str) -> bool:
    """Whether the run's controller has a state-dependent damping K* (``damping_gains``)."""
    return has_controller(results, run_id) and hasattr(
        controller_of(results.row(run_id)), "damping_gains"
    )
