"""Saving and loading a ``NeuralPH``: parameters and settings in one ``.npz`` (no pickles).

Layout: one array per parameter leaf, keyed by its path in the tree with ``/`` between
the parts (``mass_inv/0/w``: layer 0's weight of the M^-1 network; integer parts are list
indices), plus ``__settings__`` (the ``NeuralPHSettings`` as a JSON string) and
``__system__`` (the true system's plugin name). Read with ``np.load(allow_pickle=False)``.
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
from phbench.models.neural_ph import NeuralPHSettings
from phbench.nn import flatten_tree, unflatten_tree

SETTINGS_KEY = "__settings__"
SYSTEM_KEY = "__system__"
LEGACY_SETTINGS = {"spring": False, "raw_angles": True, "coordinate_scale": 1.0, "scalar_gain": 1.0}


def save_model(path: Path, system_name: str, settings: NeuralPHSettings, params: Any) -> None:
    """Write numpy ``params`` and the settings to ``path`` (.npz)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = flatten_tree(params)
    arrays[SETTINGS_KEY] = np.asarray(json.dumps(asdict(settings)))
    arrays[SYSTEM_KEY] = np.asarray(system_name)
    np.savez(path, **arrays)


def load_model(path: Path) -> tuple[str, NeuralPHSettings, dict[str, Any]]:
    """(system name, settings, numpy params) from a file written by ``save_model``."""
    if not Path(path).is_file():
        raise PhbenchError(f"no model file {str(path)!r}")
    with np.load(path, allow_pickle=False) as data:
        if SETTINGS_KEY not in data or SYSTEM_KEY not in data:
            raise PhbenchError(f"{str(path)!r} is not a NeuralPH model file")
        raw = json.loads(str(data[SETTINGS_KEY][()]))
        if "spring" not in raw:
            raw |= LEGACY_SETTINGS
        flat = {key: data[key] for key in data.files if key not in (SETTINGS_KEY, SYSTEM_KEY)}
        system_name = str(data[SYSTEM_KEY][()])
    settings = NeuralPHSettings(
        **{key: tuple(value) if isinstance(value, list) else value for key, value in raw.items()}
    )
    return system_name, settings, unflatten_tree(flat)
