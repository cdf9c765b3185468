"""What a system plugin declares: dimensions, parameters, tasks and the four pH functions.

A system is a port-Hamiltonian plant with coordinates q (n), momenta p (n) and inputs u (m)
(eq. ph-dynamics of the paper). It provides four functions of q, written against an array
namespace ``xp`` (the array API of the backend: torch or jax.numpy), batched over a leading
axis B:

- ``mass_inv(xp, q)``: M^-1(q), shape (B, n, n), symmetric positive definite;
- ``potential(xp, q)``: V(q), shape (B,);
- ``input_matrix(xp, q)``: g(q), shape (B, n, m), full column rank;
- ``damping(xp, q)``: D(q), shape (B, n, n), symmetric positive semidefinite.

Everything else (H, grad H, f, y, d) is derived once, in ``phbench.core``. Systems never
import torch or jax.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from phbench.errors import PhbenchError

Array = Any  # a backend array (torch.Tensor or jax.Array)
Namespace = Any  # an array-API namespace


@dataclass(frozen=True)
class Parameter:
    """A physical parameter with its default and optional uniform distribution U(low, high).

    Attributes:
        default: value used unless the run overrides or samples it.
        unit: SI unit, for documentation and reports.
        doc: one-line meaning.
        low, high: bounds of the uniform distribution the run may sample from (both or none).
    """

    default: float
    unit: str = ""
    doc: str = ""
    low: float | None = None
    high: float | None = None

    @property
    def has_distribution(self) -> bool:
        return self.low is not None and self.high is not None


@dataclass(frozen=True)
class Task:
    """A control task: a target state and the distribution of initial states.

    The target is z* = (q*, p* = 0). Initial states are drawn as q0 ~ U(q_low, q_high) and
    qdot0 ~ U(qdot_low, qdot_high) per coordinate (rad, rad/s), then converted to momenta
    p0 = M(q0) qdot0 by the core.
    """

    name: str
    target_q: tuple[float, ...]
    q_box: tuple[float, float] = (-2 * math.pi, 2 * math.pi)
    qdot_box: tuple[float, float] = (-math.pi, math.pi)
    doc: str = ""

    def target_state(self) -> np.ndarray:
        """z* = (q*, 0), shape (2n,)."""
        q = np.asarray(self.target_q, dtype=float)
        return np.concatenate([q, np.zeros_like(q)])


def standard_tasks(swingup_q: tuple[float, ...]) -> dict[str, Task]:
    """The paper's two tasks for an n-link pendulum: regulation to z = 0, swing-up to q*."""
    n = len(swingup_q)
    return {
        "regulation": Task("regulation", (0.0,) * n, doc="regulate to z* = 0 (hanging down)"),
        "swingup": Task("swingup", swingup_q, doc="swing up to q* with p* = 0"),
    }


class System(ABC):
    """Base class of every system plugin.

    Subclasses set the class attributes and implement the four pH functions; they do not
    override the concrete methods here. Instances are immutable: parameter values are
    fixed at construction, ``System(**overrides)``.

    Class attributes:
        name: the plugin name (``phbench list``, configs).
        n: degrees of freedom (q in R^n, p in R^n).
        m: number of inputs.
        angles: per coordinate, whether q_i is an angle in radians.
        periodic: per coordinate, whether the dynamics are 2 pi-periodic in q_i (a spring on
            the joint breaks periodicity even though q_i is an angle). Periodic coordinates
            are wrapped to (-pi, pi] when errors are measured and enter learned models as
            (cos q_i, sin q_i).
        parameters: name -> Parameter.
        tasks: name -> Task.
    """

    name: ClassVar[str]
    n: ClassVar[int]
    m: ClassVar[int]
    angles: ClassVar[tuple[bool, ...]]
    periodic: ClassVar[tuple[bool, ...]]
    parameters: ClassVar[dict[str, Parameter]]
    tasks: ClassVar[dict[str, Task]]

    def __init__(self, **values: float) -> None:
        unknown = sorted(set(values) - set(self.parameters))
        if unknown:
            known = ", ".join(sorted(self.parameters))
            raise PhbenchError(
                f"system {self.name!r} has no parameter {unknown[0]!r} (known: {known})"
            )
        resolved = {key: float(spec.default) for key, spec in self.parameters.items()}
        for key, value in values.items():
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise PhbenchError(
                    f"system {self.name!r} parameter {key!r} must be a number, got {value!r}"
                )
            if not math.isfinite(value):
                raise PhbenchError(f"system {self.name!r} parameter {key!r} must be finite")
            resolved[key] = float(value)
        self.values: dict[str, float] = resolved
        for key, value in resolved.items():
            setattr(self, key, value)

    def __repr__(self) -> str:
        args = ", ".join(f"{key}={value:g}" for key, value in self.values.items())
        return f"{type(self).__name__}({args})"

    @classmethod
    def sample_parameters(cls, rng: np.random.Generator) -> dict[str, float]:
        """Draw every parameter that has a distribution from U(low, high); others default."""
        return {
            key: float(rng.uniform(spec.low, spec.high)) if spec.has_distribution else spec.default
            for key, spec in cls.parameters.items()
        }

    def task(self, name: str) -> Task:
        try:
            return self.tasks[name]
        except KeyError:
            known = ", ".join(sorted(self.tasks))
            raise PhbenchError(
                f"system {self.name!r} has no task {name!r} (known: {known})"
            ) from None

    # -- the four pH functions of q -----------------------------------------------------
    @abstractmethod
    def mass_inv(self, xp: Namespace, q: Array) -> Array:
        """Inverse mass matrix M^-1(q): (B, n) -> (B, n, n), SPD."""

    @abstractmethod
    def potential(self, xp: Namespace, q: Array) -> Array:
        """Potential energy V(q) in J: (B, n) -> (B,)."""

    @abstractmethod
    def input_matrix(self, xp: Namespace, q: Array) -> Array:
        """Input matrix g(q): (B, n) -> (B, n, m)."""

    @abstractmethod
    def damping(self, xp: Namespace, q: Array) -> Array:
        """Natural damping D(q): (B, n) -> (B, n, n), PSD; acts on dH/dp = qdot."""


def constant_matrix(xp: Namespace, q: Array, rows: list[list[float]]) -> Array:
    """Broadcast a constant matrix to the batch of q: returns (B, r, c) in q's dtype."""
    ones = xp.ones_like(q[:, 0])
    return xp.stack([xp.stack([value * ones for value in row], axis=-1) for row in rows], axis=-2)


def diagonal_matrix(xp: Namespace, q: Array, diagonal: list[float]) -> Array:
    """A constant diagonal matrix, broadcast to the batch of q: (B, k, k)."""
    k = len(diagonal)
    return constant_matrix(
        xp, q, [[diagonal[i] if i == j else 0.0 for j in range(k)] for i in range(k)]
    )
