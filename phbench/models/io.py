"""Saving and loading a learned model: parameters and settings in one ``.npz`` (no pickles).

Layout: one array per parameter leaf, keyed by its path in the tree with ``/`` between
the parts (``mass_inv/0/w``: layer 0's weight of the M^-1 network; integer parts are list
indices), plus ``__model__`` (the model plugin's name), ``__settings__`` (its settings as a
JSON string) and ``__system__`` (the true system's plugin name). Read with
``np.load(allow_pickle=False)`` (``phbench.input_files.read_npz``), every problem one line
naming the file. A file without ``__model__`` (written before model classes were plugins)
holds the default model; the plugin reads its settings (``LearnedModel.file_settings``,
which completes the settings of older files).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from phbench.errors import PhbenchError
from phbench.input_files import array_of, read_npz, text_of
from phbench.learned_model import ModelChoice
from phbench.nn import flatten_tree, unflatten_tree
from phbench.registry import DEFAULT_MODEL, Registry, default_registry

SETTINGS_KEY = "__settings__"
SYSTEM_KEY = "__system__"
MODEL_KEY = "__model__"
MODEL = "model"


def save_model(path: Path, system_name: str, choice: ModelChoice, params: Any) -> None:
    """Write numpy ``params``, the model plugin's name and its settings to ``path`` (.npz)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = flatten_tree(params)
    arrays[MODEL_KEY] = np.asarray(choice.name)
    arrays[SETTINGS_KEY] = np.asarray(json.dumps(asdict(choice.settings)))
    arrays[SYSTEM_KEY] = np.asarray(system_name)
    np.savez(path, **arrays)


def load_model(
    path: Path, registry: Registry | None = None
) -> tuple[str, ModelChoice, dict[str, Any]]:
    """(system name, model choice, numpy params) from a file written by ``save_model``;
    one-line errors naming the file."""
    data = read_npz(path, MODEL)
    system_name = text_of(data, SYSTEM_KEY, path, MODEL)
    name = text_of(data, MODEL_KEY, path, MODEL) if MODEL_KEY in data else DEFAULT_MODEL
    raw = _json_object(text_of(data, SETTINGS_KEY, path, MODEL), path)
    try:
        factory = (registry or default_registry()).model(name)
        choice = ModelChoice(factory, factory.file_settings(raw))
    except PhbenchError as error:
        raise PhbenchError(f"{path}: {SETTINGS_KEY}: {error}") from None
    keys = (SETTINGS_KEY, SYSTEM_KEY, MODEL_KEY)
    flat = {key: value for key, value in data.items() if key not in keys}
    for key in flat:
        array_of(flat, key, None, path, MODEL)
    try:
        return system_name, choice, unflatten_tree(flat)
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
