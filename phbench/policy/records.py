"""Per-iteration records of co-learning: model errors and the policy on the true plant.

Model error on a data distribution. For N trajectories (t, z, u) collected on the TRUE
plant (momentum observation, z = (q, p), T samples at step dt, u held over each step):

- ``derivative_error`` = mean over samples of || zdot - f_theta(z, u) ||^2 (the derivative
  matching loss of ``phbench.models.losses``; units of zdot^2);
- ``err_mean``, ``err_final``: the paper's relative error Err(t) = ||z - z_hat|| /
  ||z + z_hat|| of the model replayed open loop from z(0) under the recorded inputs
  (the same zero-order hold, one rk4 step per interval), averaged over t and trajectories,
  and at t = T; ``plain_mean``, ``plain_final``: the same for ||z - z_hat|| / ||z||
  (``phbench.models.evaluation.relative_errors``; periodic coordinates wrapped).

Two distributions per record: ``step`` (step-excited trajectories, ``step_excitation``) and
``policy`` (closed loop of the true plant under the current policy, ``collect``), both
from a fixed record seed, so rows are comparable across iterations. Several models can be
scored on the same data (``model_error_rows``): the loop compares the warm-up model with the
final one on the final policy's closed loop.

Policy record: ``phbench.policy.evaluation.evaluate_controller`` on the true plant (the
controller computes u from its design model) summarised by ``summarize`` (mean effort
int |u|^2 dt and int |u|_1 dt, mean / median terminal error, success rate).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from phbench.backend import Method
from phbench.controller import Controller
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.models.data import Dataset, collect, step_excitation
from phbench.models.evaluation import relative_errors
from phbench.models.losses import derivative_loss
from phbench.nn import tree_map
from phbench.policy.evaluation import evaluate_controller, summarize
from phbench.programs import plant_program
from phbench.simulate import held_input_step, sample_initial_states
from phbench.system import Task

Array = Any
Policy = Callable[[Array, Array], Array]
RECORD_SEED = 1_000_003
MODEL_ERROR_COLUMNS: tuple[str, ...] = (
    "derivative_error",
    "err_mean",
    "err_final",
    "plain_mean",
    "plain_final",
)


@dataclass(frozen=True)
class RecordSettings:
    """Attributes:
    states: initial states per distribution (the step distribution rolls each out under
        every one of the 5^m step inputs).
    horizon, dt: length (s) and step (s) of the record trajectories.
    test: test initial states of the policy evaluation on the true plant.
    eval_horizon, eval_dt: its horizon and rk4 step (s).
    method: the solver of the record trajectories and replays.
    seed: seed of the record initial states (disjoint from training seeds).
    """

    states: int = 16
    horizon: float = 0.5
    dt: float = 0.01
    test: int = 200
    eval_horizon: float = 5.0
    eval_dt: float = 0.02
    method: Method = "rk4"
    seed: int = RECORD_SEED

    def __post_init__(self) -> None:
        if self.states < 1 or self.test < 1:
            raise PhbenchError("record states and test states must be >= 1")


def policy_of(controller: Controller, params: Any, design: PortHamiltonian, task: Task) -> Policy:
    """u = policy(t, z) for plant states z (B, 2n): the controller on its design model.

    ``params`` is a numpy tree. The design model's state is the plant's (q, p) (momentum
    observation), so the plant state is passed through unchanged.
    """
    arrays = tree_map(design.backend.asarray, params)
    return lambda t, z: controller.control(t, z, arrays, design, task)


def replay(model: PortHamiltonian, data: Dataset, method: Method = "rk4") -> np.ndarray:
    """The model rolled out from data.z[:, 0] under the recorded inputs: (N, T, 2n)."""
    backend = model.backend
    # one compiled held-input step (the model's weights traced: one compile per structure
    # and shape for every model of a run), looped on the host
    step = held_input_step(model, data.dt, method)
    z = backend.asarray(data.z[:, 0])
    states = [data.z[:, 0]]
    with backend.no_graph():
        for k in range(len(data.t) - 1):
            z = step(z, backend.asarray(data.u[:, k]))
            states.append(backend.to_numpy(z))
    return np.stack(states, axis=1).astype(float)


def model_errors(model: PortHamiltonian, data: Dataset, method: Method = "rk4") -> dict[str, float]:
    """The ``MODEL_ERROR_COLUMNS`` of a model on true-plant data (see the module)."""
    if data.observation != "momentum":
        raise PhbenchError("co-learning records need momentum observations")
    backend, width = model.backend, data.z.shape[-1]
    loss = plant_program(model, (), _momentum_derivative_loss)
    with backend.no_graph():
        derivative = loss(
            backend.asarray(data.z.reshape(-1, width)),
            backend.asarray(data.zdot.reshape(-1, width)),
            backend.asarray(data.u.reshape(-1, data.u.shape[-1])),
        )
        derivative_error = float(np.mean(backend.to_numpy(derivative)))
    guess = replay(model, data, method)
    periodic = tuple(getattr(model.system, "periodic", (False,) * model.n))
    err, plain = relative_errors(data.z.copy(), guess, periodic)
    return {
        "derivative_error": derivative_error,
        "err_mean": float(err.mean()),
        "err_final": float(err[:, -1].mean()),
        "plain_mean": float(plain.mean()),
        "plain_final": float(plain[:, -1].mean()),
    }


def _momentum_derivative_loss(model: PortHamiltonian, z: Array, zdot: Array, u: Array) -> Array:
    return derivative_loss(model, z, zdot, u, "momentum")


def record_data(
    plant: PortHamiltonian, policy: Policy, task: Task, settings: RecordSettings
) -> dict[str, Dataset]:
    """The two record distributions on the TRUE plant: ``step`` and ``policy``."""
    options = {"horizon": settings.horizon, "dt": settings.dt, "method": settings.method}
    z0 = sample_initial_states(plant, task, settings.states, settings.seed)
    with plant.backend.no_graph():
        return {
            "step": step_excitation(plant, task, settings.states, seed=settings.seed, **options),
            "policy": collect(plant, policy, z0, **options),
        }


def model_error_rows(
    plant: PortHamiltonian,
    models: Mapping[str, PortHamiltonian],
    policy: Policy,
    task: Task,
    settings: RecordSettings,
) -> list[dict[str, Any]]:
    """One row per model and distribution: ``model`` (the key in ``models``),
    ``distribution`` and the ``MODEL_ERROR_COLUMNS``, all models on the same record data."""
    data = record_data(plant, policy, task, settings)
    return [
        {"model": label, "distribution": name, **model_errors(model, dataset, settings.method)}
        for label, model in models.items()
        for name, dataset in data.items()
    ]


def evaluate_policy(
    controller: Controller,
    params: Any,
    plant: PortHamiltonian,
    design: PortHamiltonian,
    task: Task,
    settings: RecordSettings,
    step_check: bool = True,
) -> tuple[pd.DataFrame, dict[str, float]]:
    """(episode table, summary) of the controller, designed on ``design``, on the plant;
    ``step_check``: also at half the step (``evaluate_controller``)."""
    with plant.backend.no_graph():
        episodes = evaluate_controller(
            controller,
            params,
            plant,
            task,
            model=design,
            count=settings.test,
            horizon=settings.eval_horizon,
            dt=settings.eval_dt,
            step_check=step_check,
        )
    return episodes, summarize(episodes)
