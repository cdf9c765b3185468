"""One model-learning run: step-excited data from the plant, a model fit, its evaluation.

The run (``learn_model``) draws ``trajectories`` initial states from the task (seed stream
``warmup_data`` of the run seed, ``phbench.seeds``), excites the plant with every constant
input of the step grid for ``step_horizon`` s (``phbench.models.data.step_excitation``),
fits the learned model (a model plugin, ``phbench.learned_model.ModelChoice``) from its
``init_params`` (stream ``model_init``) with
``phbench.models.training.fit``, and evaluates the best-validation parameters against the
plant (``phbench.models.evaluation``):

- ``rollout_error``: Err(t) and Plain(t) of ``eval_states`` unforced rollouts from the
  fixed test states (``TEST_SEED``, the same for every seed and setting) over
  ``eval_horizon`` s at dt = 0.01 s;
- ``component_error``: M^-1, grad V, g and D on the task's q grid (41 points per coordinate
  for one link, 21 for two), raw and with the velocity-data scale c fitted out; only for a
  model of ``port_hamiltonian`` structure (others have no such components: no rows).

Velocity data (q, qdot) needs a model that maps qdot to its momentum, p = M_theta(q) qdot:
a ``port_hamiltonian`` one (the ``fit`` kind refuses another).

The experiment kind ``fit`` runs it (one run of it: ``phbench fit-model``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from phbench.backend import Backend
from phbench.core import PortHamiltonian, bind
from phbench.learned_model import LearnedModel, ModelChoice
from phbench.models.data import Dataset, step_excitation
from phbench.models.evaluation import (
    COMPONENT_COLUMNS,
    component_error_table,
    q_grid,
    relative_errors,
    rollout_error_table,
    rollouts,
)
from phbench.models.training import FitResult, TrainSettings, fit
from phbench.nn import tree_map
from phbench.seeds import TEST_SEED, stream
from phbench.simulate import sample_initial_states
from phbench.system import System, Task

#: Time step of the evaluation rollouts (s).
EVAL_DT = 0.01


@dataclass(frozen=True)
class DataSettings:
    """Attributes:
    trajectories: initial states of the step-excited data (each x every step input).
    step_horizon: length of each step-excited trajectory (s; the paper's 0.15 s).
    observation: ``momentum`` (q, p) or ``velocity`` (q, qdot) data.
    noise_std: standard deviation of the Gaussian measurement noise.
    """

    trajectories: int = 512
    step_horizon: float = 0.15
    observation: str = "momentum"
    noise_std: float = 0.0


@dataclass(frozen=True)
class EvalSettings:
    """Attributes: ``states`` test rollouts of ``horizon`` s."""

    states: int = 512
    horizon: float = 3.0


@dataclass
class ModelStudy:
    """Attributes:
    model: the learned model with its settings (parameters in ``fit.params``).
    data: the training data.
    fit: the fit's result (status, history, best parameters, wall time).
    rollout_error: one row per evaluation time (``rollout_error_table``).
    component_error: one row per component and grid point; ``scale``: the fitted c.
    """

    model: LearnedModel
    data: Dataset
    fit: FitResult
    rollout_error: pd.DataFrame
    component_error: pd.DataFrame
    scale: float


def learn_model(
    system: System,
    task: Task,
    backend: Backend,
    model_choice: ModelChoice,
    train: TrainSettings,
    data_settings: DataSettings,
    evaluation: EvalSettings,
    seed: int,
) -> ModelStudy:
    """The run of the module docstring; ``train.seed`` splits and shuffles the data."""
    plant = PortHamiltonian(system, backend)
    data = step_excitation(
        plant,
        task,
        data_settings.trajectories,
        horizon=data_settings.step_horizon,
        seed=stream(seed, "warmup_data"),
        observation=data_settings.observation,
        noise_std=data_settings.noise_std,
    )
    model = model_choice.create(system, stream(seed, "model_init"))
    result = fit(model, data, backend, train)
    learned = bind(model.with_params(tree_map(backend.asarray, result.params)), backend)
    z0 = backend.to_numpy(sample_initial_states(plant, task, evaluation.states, TEST_SEED))
    ts, z, z_hat = rollouts(plant, learned, z0, evaluation.horizon, EVAL_DT, data.observation)
    errors = rollout_error_table(ts, *relative_errors(z, z_hat, system.periodic))
    if model_choice.structure == "port_hamiltonian":
        grid = q_grid(task, 41 if system.n == 1 else 21)
        components, scale = component_error_table(plant, learned, grid)
    else:
        components, scale = pd.DataFrame(columns=list(COMPONENT_COLUMNS)), float("nan")
    return ModelStudy(model, data, result, errors, components, scale)


def error_at(table: pd.DataFrame, t: float, column: str = "err_mean") -> float:
    """``column`` of the rollout-error row nearest to time ``t`` (s)."""
    times = table["t"].to_numpy(dtype=float)
    return float(table[column].to_numpy(dtype=float)[int(np.argmin(np.abs(times - t)))])
