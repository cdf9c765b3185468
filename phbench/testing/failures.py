"""How a contract check reports: a failure names the property and where it failed.

A check raises ``ContractError`` with one readable sentence (the property, the plant, the
state and the numbers), or ``NotApplicableError`` when the property does not apply to the case
(e.g. a controller that needs m = n on an underactuated plant). Anything else a plugin
raises is reported as a failure too, with the file and line where it was raised.
"""

from __future__ import annotations

import traceback
from collections.abc import Sequence
from pathlib import Path

import numpy as np


class ContractError(AssertionError):
    """A plugin violates its contract; the message says which property and where."""


class NotApplicableError(Exception):
    """The check does not apply to this case; the message says why."""


def vector(values: Sequence[float] | np.ndarray) -> str:
    """A short, reproducible rendering of a state: ``(0.3125, -2.094)``."""
    return "(" + ", ".join(f"{float(value):.6g}" for value in np.ravel(values)) + ")"


def state(z: np.ndarray, n: int) -> str:
    """``q = (...), p = (...)`` of one state z (2n,)."""
    return f"q = {vector(z[:n])}, p = {vector(z[n:])}"


#: array and solver libraries: an error raised inside them is placed at its caller
LIBRARIES = frozenset(
    ("array_api_compat", "diffrax", "equinox", "jax", "jaxlib", "numpy", "torch", "torchdiffeq")
)


def raised(error: BaseException) -> str:
    """``ValueError: message (raised at file.py:42 in potential)`` for an unexpected error,
    at the innermost frame outside the array libraries (the plugin's or phbench's line)."""
    frames = traceback.extract_tb(error.__traceback__)
    if not frames:
        return f"{type(error).__name__}: {error}"
    ours = [frame for frame in frames if not LIBRARIES & set(Path(frame.filename).parts)]
    frame = (ours or frames)[-1]
    where = f"{frame.filename}:{frame.lineno} in {frame.name}"
    return f"{type(error).__name__}: {error} (raised at {where})"
