"""Tiny sweeps of every experiment kind on torch float64 (importable as ``tiny_stores`` with
tests/ on the path): ``build(name, root)`` runs ``CONFIGS[name]`` in-process into ``root``.

``simulate``, ``fit``, ``policy`` and ``colearn`` stores at the toy sizes of
tests/tiny_options.py, and ``mixed``: a simulate sweep whose runs ended ok, diverged and
failed.
"""

from __future__ import annotations

import io
from pathlib import Path

from tiny_options import COLEARN, FIT, POLICY

from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.runner import run_sweep

TORCH = {"name": "torch", "dtype": "float64"}
SIMULATE = {"batch": 2, "horizon": 0.1, "dt": 0.05}
CONFIGS = {
    "simulate": {
        "experiment": {"kind": "simulate"},
        "base": {"system": {"name": "planar"}, "options": SIMULATE},
        "sweep": {"seeds": [0, 1]},
    },
    "fit": {
        "experiment": {"kind": "fit"},
        "base": {"system": {"name": "torsional"}, "options": FIT | {"mass_hidden": [4]}},
    },
    "policy": {
        "experiment": {"kind": "policy"},
        "base": {"system": {"name": "torsional"}, "options": POLICY | {"controller": "oes"}},
    },
    "colearn": {
        "experiment": {"kind": "colearn"},
        "base": {"system": {"name": "torsional"}, "options": COLEARN},
    },
    # one run ok, one diverged (|H| beyond a tiny threshold), one failed (no such device)
    "mixed": {
        "experiment": {"kind": "simulate"},
        "base": {"system": {"name": "planar"}, "options": SIMULATE},
        "sweep": {
            "zip": [
                {
                    "base.options.divergence_threshold": [1e6, 1e-9, 1e6],
                    "base.backend.device": ["cpu", "cpu", "nowhere"],
                }
            ]
        },
    },
}


def build(name: str, root: Path) -> Path:
    """The store of ``CONFIGS[name]``, swept in-process on torch float64 under ``root``."""
    config = {"name": name, **CONFIGS[name]}
    config["base"] = {"backend": TORCH, **config["base"]}
    parsed = parse_config(config, f"{name}.yaml")
    return run_sweep(parsed, f"{name}.yaml", InProcess(), root, stream=io.StringIO()).folder
