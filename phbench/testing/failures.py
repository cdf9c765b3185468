"""How a contract check reports: a failure names the property and where it failed.

A check raises ``ContractError`` with one readable sentence (the property, the plant, the
state and the numbers), ``NotApplicableError`` when the property does not apply to the case
(e.g. a controller that needs m = n on an underactuated plant), or ``NotRunError`` when a
check it depends on fails (a system whose functions disagree with its declared n and m).
Anything else a plugin raises is reported as a failure too, with the file and line where it
was raised.
"""

from __future__ import annotations

import re
import traceback
from collections.abc import Sequence
from pathlib import Path

import numpy as np


class ContractError(AssertionError):
    """A plugin violates its contract; the message says which property and where."""


class NotApplicableError(Exception):
    """The check does not apply to this case; the message says why."""


class NotRunError(Exception):
    """The case was not run: a check it depends on fails; the message names it and why."""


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


Frame = tuple[str, int, str]  # file, line, function

#: a frame of a traceback as Python prints it
FRAME = re.compile(r'File "(?P<file>[^"]+)", line (?P<line>\d+), in (?P<name>\S+)')


def _innermost(frames: Sequence[Frame]) -> str:
    """``file.py:42 in potential``: the innermost frame outside the array libraries (the
    plugin's or phbench's line), else the innermost one."""
    ours = [frame for frame in frames if not LIBRARIES & set(Path(frame[0]).parts)]
    file, line, name = (ours or frames)[-1]
    return f"{file}:{line} in {name}"


def location(error: BaseException) -> str:
    """`` (raised at file.py:42 in potential)`` for a raised error; empty when it carries no
    traceback."""
    frames = [
        (f.filename, f.lineno or 0, f.name) for f in traceback.extract_tb(error.__traceback__)
    ]
    return f" (raised at {_innermost(frames)})" if frames else ""


def raised(error: BaseException) -> str:
    """``ValueError: message (raised at file.py:42 in potential)`` for an unexpected error."""
    return f"{type(error).__name__}: {error}{location(error)}"


def raised_in(text: str) -> str:
    """`` (raised at file.py:42 in control)`` for a traceback stored as text; empty when it
    holds no frame."""
    frames = [(m["file"], int(m["line"]), m["name"]) for m in FRAME.finditer(text)]
    return f" (raised at {_innermost(frames)})" if frames else ""
