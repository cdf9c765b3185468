"""The shapes of a plugin's outputs, checked once where a run first meets the plugin.

A system declares n (q in R^n) and m (u in R^m); its four functions of q (B, n) must return

- ``mass_inv``: M^-1(q), shape (B, n, n);
- ``potential``: V(q), shape (B,);
- ``input_matrix``: g(q), shape (B, n, m);
- ``damping``: D(q), shape (B, n, n);

and a controller's ``control(t, z, ...)`` must return u of shape (B, m) for states z
(B, 2n). A mismatch (code written for 3 joints in a plant that declares 2, a u that lost
its input axis) would otherwise surface steps later as an ``IndexError`` deep in the core,
naming neither the plugin nor the shape it owes. ``check_system`` evaluates the four
functions once, on a probe batch of ``PROBE_BATCH`` configurations, when a system is first
bound to a backend (``phbench.core.PortHamiltonian``; once per system class and backend in
a process), and ``check_input`` is what ``phbench.Controller`` applies to the first u of a
controller object. Both raise ``ShapeError``: one line naming the plugin, the function and
the shapes it returned and owes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench.errors import PluginError

Array = Any

#: configurations of the probe batch: a number no declared dimension is likely to equal,
#: so that a transposed output does not pass for the right one
PROBE_BATCH = 7

#: function -> the symbols of its output's shape
SYSTEM_SHAPES: dict[str, tuple[str, ...]] = {
    "mass_inv": ("B", "n", "n"),
    "potential": ("B",),
    "input_matrix": ("B", "n", "m"),
    "damping": ("B", "n", "n"),
}

_checked: dict[tuple[Any, ...], ShapeError | None] = {}


class ShapeError(PluginError):
    """A plugin's function returned an output of another shape than its declaration says
    (or failed on inputs of the declared shapes); the message names the plugin, the
    function and both shapes."""


def symbols(names: tuple[str, ...]) -> str:
    """``(B, n, m)`` of the symbols ``("B", "n", "m")``; ``(B,)`` of one."""
    return f"({names[0]},)" if len(names) == 1 else f"({', '.join(names)})"


def expected_shapes(n: int, m: int, batch: int) -> dict[str, tuple[int, ...]]:
    """Function -> the shape it owes for ``batch`` configurations of a plant with n degrees
    of freedom and m inputs (``SYSTEM_SHAPES``)."""
    sizes = {"B": batch, "n": n, "m": m}
    return {name: tuple(sizes[s] for s in shape) for name, shape in SYSTEM_SHAPES.items()}


def probe_configurations(system: Any, batch: int = PROBE_BATCH) -> np.ndarray:
    """q (batch, n): every row the target q* of the system's first task by name (where the
    plant is surely defined), or zeros when that target has not n entries."""
    tasks = getattr(system, "tasks", {})
    target = np.asarray(tasks[min(tasks)].target_q, dtype=float) if tasks else np.zeros(0)
    row = target if target.shape == (system.n,) else np.zeros(system.n)
    return np.tile(row, (batch, 1))


def function_problem(system: Any, backend: Any, q: np.ndarray) -> tuple[str, Exception | None]:
    """The first of the four functions (``SYSTEM_SHAPES``) that raises on q (B, n) or returns
    another shape than it owes, as (the line, the exception it raised or None); ("", None)
    when all four agree with n and m.

    The line reads ``mass_inv returned shape (7, 3, 3) for q of shape (7, 2), expected
    (7, 2, 2) = (B, n, n)``.
    """
    owed = expected_shapes(system.n, system.m, len(q))
    with backend.no_graph():
        q_array = backend.asarray(q)
        for name, shape in owed.items():
            try:
                value = getattr(system, name)(backend.xp, q_array)
            except Exception as error:  # any error on a q of the declared shape
                message = f"{type(error).__name__}: {error}".splitlines()[0]
                return f"{name}, given q of shape {q.shape} = (B, n), raised {message}", error
            returned = tuple(int(size) for size in getattr(value, "shape", ()))
            if returned != shape:
                return (
                    f"{name} returned shape {returned} for q of shape {q.shape}, expected "
                    f"{shape} = {symbols(SYSTEM_SHAPES[name])}"
                ), None
    return "", None


def single_plant(system: Any) -> Any:
    """The system itself, or the first plant of a batch of plants (parameter values (P,),
    ``phbench.programs.plant_batch``): the probe is about the code, not the batch."""
    values = getattr(system, "values", {})
    if all(getattr(value, "ndim", 0) == 0 for value in values.values()):
        return system
    return system.with_values(
        {key: value[0] if getattr(value, "ndim", 0) else value for key, value in values.items()}
    )


def system_shape_error(system: Any, backend: Any) -> ShapeError | None:
    """The ``ShapeError`` of a system whose functions disagree with its n and m on the probe
    batch (``function_problem``), its cause attached; None when they agree."""
    line, cause = function_problem(single_plant(system), backend, probe_configurations(system))
    if not line:
        return None
    error = ShapeError(
        f"system {system.name!r} declares n = {system.n}, m = {system.m}, but {line}"
    )
    error.__cause__ = cause
    return error


def check_system(system: Any, backend: Any) -> None:
    """Raise the system's ``ShapeError``, if any: probed once per system class and backend
    (``Backend.program_key``) in a process, the verdict kept."""
    key = (type(system), *backend.program_key())
    if key not in _checked:
        _checked[key] = system_shape_error(system, backend)
    error = _checked[key]
    if error is not None:
        raise ShapeError(str(error)) from error.__cause__


def check_input(controller: str, u: Array, z: Array, m: int) -> None:
    """Raise ``ShapeError`` unless u has shape (B, m) for states z (B, 2n)."""
    batch = int(z.shape[0])
    returned = tuple(int(size) for size in getattr(u, "shape", ()))
    if returned != (batch, m):
        raise ShapeError(
            f"controller {controller!r} returned u of shape {returned} for a batch of {batch} "
            f"states; expected {(batch, m)} = (B, m)"
        )
