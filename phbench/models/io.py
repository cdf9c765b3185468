"""Saving and loading a ``NeuralPH``: parameters and settings in one ``.npz`` (no pickles).

Layout: one array per parameter leaf, keyed by its path in the tree with ``/`` between
the parts (``mass_inv/0/w``: layer 0's weight of the M^-1 network; integer parts are list
indices), plus ``__settings__`` (the ``NeuralPHSettings`` as a JSON string) and
``__system__`` (the true system's plugin name). Read with ``np.load(allow_pickle=False)``
(``phbench.inputs.read_npz``), every problem one line naming the file.
A file written before the spring prior existed (its settings lack ``spring``) is read with
the settings of that model: no spring, raw angle features, q unscaled, scalar gain 1.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from phbench.errors import PhbenchError
from phbench.inputs import array_of, read_npz, text_of
from phbench.models.neural_ph import NeuralPHSettings
from phbench.nn import flatten_tree, unflatten_tree

SETTINGS_KEY = "__settings__"
SYSTEM_KEY = "__system__"
MODEL = "model"
LEGACY_SETTINGS = {"spring": False, "raw_angles": True, "coordinate_scale": 1.0, "scalar_gain": 1.0}


def save_model(path: Path, system_name: str, settings: NeuralPHSettings, params: Any) -> None:
    """Write numpy ``params`` and the settings to ``path`` (.npz)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = flatten_tree(params)
    arrays[SETTINGS_KEY] = np.asarray(json.dumps(asdict(settings)))
    arrays[SYSTEM_KEY] = np.asarray(system_name)
    np.savez(path, **arrays)


def load_model(path: Path) -> tuple[str, NeuralPHSettings, dict[str, Any]]:
    """(system name, settings, numpy params) from a file written by ``save_model``; one-line
    errors naming the file."""
    data = read_npz(path, MODEL)
    system_name = text_of(data, SYSTEM_KEY, path, MODEL)
    settings = _settings(_json_object(text_of(data, SETTINGS_KEY, path, MODEL), path), path)
    flat = {key: value for key, value in data.items() if key not in (SETTINGS_KEY, SYSTEM_KEY)}
    for key in flat:
        array_of(flat, key, None, path, MODEL)
    try:
        return system_name, settings, unflatten_tree(flat)
    except KeyError:
        raise PhbenchError(f"{path}: parameter names are not a tree of layers") from None


def _json_object(text: str, path: Path) -> dict[str, Any]:
    """The JSON object of the settings string."""
    try:
        raw = json.loads(text)
    except ValueError as error:
        raise PhbenchError(f"{path}: {SETTINGS_KEY} is not JSON ({error})") from None
    if not isinstance(raw, dict):
        raise PhbenchError(f"{path}: {SETTINGS_KEY} is not a JSON object")
    return raw


def _settings(raw: dict[str, Any], path: Path) -> NeuralPHSettings:
    """The settings of a model file (legacy ones completed, see the module)."""
    if "spring" not in raw:
        raw |= LEGACY_SETTINGS
    values = {key: tuple(value) if isinstance(value, list) else value for key, value in raw.items()}
    try:
        return NeuralPHSettings(**values)
    except (TypeError, PhbenchError) as error:
        raise PhbenchError(f"{path}: {SETTINGS_KEY}: {error}") from None
