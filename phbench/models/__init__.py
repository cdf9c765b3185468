"""Learning structured port-Hamiltonian models from trajectory data (issue 3).

- ``neural_ph``: the model ``NeuralPH`` (learned M^-1, V, g, D) and its settings;
- ``data``: trajectory collection from a plant, the ``Dataset`` schema, npz files;
- ``losses``: derivative-matching and rollout losses, observed/model state conversions;
- ``training``: the minibatch fit with validation, early stopping and divergence checks;
- ``evaluation``: rollout errors Err(t) and component errors against the truth;
- ``io``: saving and loading a fitted model (npz).
"""

from phbench.models.data import (
    Dataset,
    collect,
    input_levels,
    load_dataset,
    save_dataset,
    step_excitation,
)
from phbench.models.io import load_model, save_model
from phbench.models.neural_ph import NeuralPH, NeuralPHSettings, init_params
from phbench.models.training import FitResult, TrainSettings, fit

__all__ = [
    "Dataset",
    "FitResult",
    "NeuralPH",
    "NeuralPHSettings",
    "TrainSettings",
    "collect",
    "fit",
    "init_params",
    "input_levels",
    "load_dataset",
    "load_model",
    "save_dataset",
    "save_model",
    "step_excitation",
]
