"""Learning models of a plant from trajectory data.

The model classes are plugins (``phbench.LearnedModel``, the ``model`` plugin kind; the
built-in ``neural_ph`` is the structured NeuralPH of learned M^-1, V, g, D); this package
is what every model class shares:

- ``data``: trajectory collection from a plant, the ``Dataset`` schema, npz files;
- ``losses``: derivative-matching and rollout losses, observed/model state conversions;
- ``training``: the minibatch fit with validation, early stopping and divergence checks;
- ``evaluation``: rollout errors Err(t) and component errors against the truth;
- ``io``: saving and loading a fitted model (npz);
- ``study``: one model-learning run (data, fit, evaluation).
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
from phbench.models.training import FitResult, TrainSettings, fit

__all__ = [
    "Dataset",
    "FitResult",
    "TrainSettings",
    "collect",
    "fit",
    "input_levels",
    "load_dataset",
    "load_model",
    "save_dataset",
    "save_model",
    "step_excitation",
]
