"""Resolved run specs, their stable hashes and what a finished run hands back.

A run spec is a plain JSON-able dict with everything a run depends on::

    {"system": {"name": "planar", "parameters": {"mass": 1.0, ...}},
     "task": "swingup",
     "backend": {"name": "torch", "dtype": "float64", "device": "cpu"},
     "experiment": {"kind": "simulate", "options": {...}},
     "seed": 0}

Its ``run_id`` is the first 16 hex digits of the sha256 of the canonical JSON of the spec
together with the versions of phbench, the system and backend plugins and the experiment
kind: the same content and code give the same id, so a rerun finds its finished runs. A
run's worker (``phbench.sweep.worker``) hands its ``RunOutcome`` to the sweep, which stores
it (``phbench.sweep.store``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from phbench import __version__

if TYPE_CHECKING:
    import pandas as pd

RUN_ID_LENGTH = 16


def canonical_json(value: Any) -> str:
    """Sorted keys, no spaces, ASCII, no NaN: the same content gives the same text."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def run_hash(spec: dict[str, Any], versions: dict[str, str]) -> str:
    """The run id of a resolved spec under the given code versions."""
    digest = hashlib.sha256(canonical_json({"spec": spec, "versions": versions}).encode())
    return digest.hexdigest()[:RUN_ID_LENGTH]


def code_versions(
    system: tuple[str, str], backend: tuple[str, str], experiment: tuple[str, str]
) -> dict[str, str]:
    """Versions that enter the hash: phbench, and (distribution, version) of each plugin."""
    return {
        "phbench": __version__,
        "system": " ".join(system),
        "backend": " ".join(backend),
        "experiment": " ".join(experiment),
    }


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes:
        run_id: the stable hash of ``spec`` and ``versions``.
        spec: the resolved spec (JSON-able).
        versions: the code versions in the hash (stored as provenance).
        swept: the swept values of this run, by their ``runs`` column, and ``seed``.
        module: the module that defines the experiment kind (imported by workers).
    """

    run_id: str
    spec: dict[str, Any]
    versions: dict[str, str]
    swept: dict[str, Any]
    module: str


@dataclass
class RunOutcome:
    """A finished run: its status, message, wall time and tables (``runs`` among them)."""

    run_id: str
    status: str
    message: str
    wall_time_s: float
    tables: dict[str, pd.DataFrame]
