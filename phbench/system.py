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
name an array library: ``xp`` is the only one they see.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from phbench.errors import PhbenchError

Array = Any  # a backend array (torch.Tensor or jax.Array)
Namespace = Any  # an array-API namespace


Admissible = Literal["real", "positive", "nonnegative"]
ADMISSIBLE: dict[str, str] = {
    "real": "finite",
    "positive": "positive (> 0)",
    "nonnegative": "non-negative (>= 0)",
}


@dataclass(frozen=True)
class Parameter:
    """A physical parameter with its default and optional uniform distribution U(low, high).

    Attributes:
        default: value used unless the run overrides or samples it.
        unit: SI unit, for documentation and reports.
        doc: one-line meaning.
        low, high: bounds of the uniform distribution the run may sample from (both or none).
        admissible: the values that make physical sense: ``positive`` (a mass, length,
            inertia, gravity), ``nonnegative`` (a friction, a stiffness) or ``real`` (any
            finite value, e.g. a rest angle). A run with a value outside is refused.
    """

    default: float
    unit: str = ""
    doc: str = ""
    low: float | None = None
    high: float | None = None
    admissible: Admissible = "real"

    @property
    def has_distribution(self) -> bool:
        return self.low is not None and self.high is not None

    def admits(self, value: float) -> bool:
        """Whether ``value`` is finite and inside the admissible set."""
        if not math.isfinite(value):
            return False
        if self.admissible == "positive":
            return value > 0
        return self.admissible == "real" or value >= 0


Box = tuple[float, float] | tuple[tuple[float, float], ...]
TaskCost = Literal["likelihood", "quadratic"]
TASK_COSTS: tuple[str, ...] = ("likelihood", "quadratic")


@dataclass(frozen=True)
class Task:
    """A control task: a target state, the distribution of initial states and the objective.

    The target is z* = (q*, p* = 0). Initial states are drawn as q0_i ~ U(q_box_i) and
    qdot0_i ~ U(qdot_box_i) per coordinate (the coordinate's unit: rad or m, per s for
    qdot), then converted to momenta p0 = M(q0) qdot0 by the core. A box is one
    (low, high) pair for every coordinate or one pair per coordinate; low == high fixes
    the coordinate (e.g. qdot_box = (0, 0): start at rest).

    ``cost`` is what policy training minimises (``phbench.policy.costs``):
    ``likelihood``, the negative log-likelihood of z_T under N(z*, sigma^2 I) plus the L1
    effort (the paper's regulation cost), or ``quadratic``, e^T Q e plus the quadratic
    effort (its swing-up cost). An episode succeeds when its final position error
    |q_T - q*| (periodic angles wrapped) is below ``success_radius`` (the coordinates'
    unit) and it did not diverge.
    """

    name: str
    target_q: tuple[float, ...]
    q_box: Box = (-2 * math.pi, 2 * math.pi)
    qdot_box: Box = (-math.pi, math.pi)
    doc: str = ""
    cost: TaskCost = "quadratic"
    success_radius: float = 0.05

    def __post_init__(self) -> None:
        for box in ("q_box", "qdot_box"):
            self._limits(box)
        if self.cost not in TASK_COSTS:
            raise PhbenchError(
                f"task {self.name!r}: cost must be one of {', '.join(TASK_COSTS)}, "
                f"got {self.cost!r}"
            )
        if not (math.isfinite(self.success_radius) and self.success_radius > 0):
            raise PhbenchError(
                f"task {self.name!r}: success_radius must be positive, got {self.success_radius!r}"
            )

    @property
    def n(self) -> int:
        """Degrees of freedom: the length of q*."""
        return len(self.target_q)

    def _limits(self, box: str) -> tuple[np.ndarray, np.ndarray]:
        declared = getattr(self, box)
        where = f"task {self.name!r}: {box} = {declared!r}"
        try:
            pairs = np.asarray(declared, dtype=float)
        except (TypeError, ValueError):
            raise PhbenchError(f"{where} is not numbers") from None
        if pairs.shape == (2,):
            pairs = np.tile(pairs, (self.n, 1))
        if pairs.shape != (self.n, 2):
            raise PhbenchError(
                f"{where}: give one (low, high) pair or {self.n} pairs, one per coordinate"
            )
        low, high = pairs[:, 0], pairs[:, 1]
        if not (np.all(np.isfinite(pairs)) and np.all(low <= high)):
            raise PhbenchError(f"{where} is not finite with low <= high")
        return low, high

    def q_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the initial q per coordinate, each of shape (n,)."""
        return self._limits("q_box")

    def qdot_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the initial qdot per coordinate, each of shape (n,)."""
        return self._limits("qdot_box")

    def q_extent(self) -> tuple[np.ndarray, np.ndarray]:
        """``q_limits`` with every fixed coordinate widened to its value +- ``FIXED_SPAN``:
        the extent of grids and figure axes over q, (n,) each."""
        return widened(*self.q_limits())

    def qdot_extent(self) -> tuple[np.ndarray, np.ndarray]:
        """``qdot_limits`` widened likewise: the extent of grids over qdot, (n,) each."""
        return widened(*self.qdot_limits())

    def target_state(self) -> np.ndarray:
        """z* = (q*, 0), shape (2n,)."""
        q = np.asarray(self.target_q, dtype=float)
        return np.concatenate([q, np.zeros_like(q)])


#: Half-width (the coordinate's unit) of a fixed coordinate's extent in grids and figures.
FIXED_SPAN = 1.0
#: The task a run of a system takes by default when the system declares it.
SWINGUP = "swingup"


def widened(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) with every empty interval (low == high) widened to +- ``FIXED_SPAN``."""
    fixed = low == high
    return np.where(fixed, low - FIXED_SPAN, low), np.where(fixed, high + FIXED_SPAN, high)


def standard_tasks(swingup_q: tuple[float, ...]) -> dict[str, Task]:
    """The paper's two tasks for an n-link pendulum: regulation to z = 0, swing-up to q*."""
    n = len(swingup_q)
    return {
        "regulation": Task(
            "regulation", (0.0,) * n, doc="regulate to z* = 0 (hanging down)", cost="likelihood"
        ),
        "swingup": Task("swingup", swingup_q, doc="swing up to q* with p* = 0", cost="quadratic"),
    }


#: The kinds of model error a perturbed design plant makes (the seed's sensitivity study):
#: spring stiffness, damping, inertia and the scale of the gravitational potential.
PERTURBATION_ROLES: tuple[str, ...] = ("stiffness", "damping", "inertia", "potential")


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
        units: per coordinate, the unit of q_i (``rad`` or ``m``; default: ``rad`` for the
            angles, ``m`` for the others), used by figures and tables (``coordinate_units``).
        perturbation_roles: role -> the parameters that a relative error of that role
            scales in the perturbed paradigm (roles: ``PERTURBATION_ROLES``); a role the
            system leaves out has no parameter here and is skipped (default: none).
        default_task: the task a run takes when its config or command names none
            (``task_by_default``; default: ``swingup`` when declared, else the first task).
    """

    name: ClassVar[str]
    n: ClassVar[int]
    m: ClassVar[int]
    angles: ClassVar[tuple[bool, ...]]
    periodic: ClassVar[tuple[bool, ...]]
    parameters: ClassVar[dict[str, Parameter]]
    tasks: ClassVar[dict[str, Task]]
    units: ClassVar[tuple[str, ...] | None] = None
    perturbation_roles: ClassVar[dict[str, tuple[str, ...]]] = {}
    default_task: ClassVar[str | None] = None

    @classmethod
    def task_by_default(cls) -> str:
        """The task of a run that names none: ``default_task``, else ``swingup`` when the
        system declares it, else its first declared task."""
        if cls.default_task is not None:
            return cls.default_task
        return SWINGUP if SWINGUP in cls.tasks else next(iter(cls.tasks), SWINGUP)

    @classmethod
    def coordinate_units(cls) -> tuple[str, ...]:
        """The unit of each q_i: ``units`` if declared, else rad for angles and m otherwise."""
        if cls.units is not None:
            return tuple(cls.units)
        return tuple("rad" if angle else "m" for angle in cls.angles)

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
            spec = self.parameters[key]
            if not spec.admits(value):
                raise PhbenchError(
                    f"system {self.name!r} parameter {key!r} must be "
                    f"{ADMISSIBLE[spec.admissible]}, got {value!r}"
                )
            resolved[key] = float(value)
        #: name -> value: a float, or a backend array in a system made by ``with_values``
        self.values: dict[str, Any] = resolved
        for key, value in resolved.items():
            setattr(self, key, value)

    def __repr__(self) -> str:
        args = ", ".join(
            f"{key}={value:g}" if isinstance(value, float) else f"{key}=<array>"
            for key, value in self.values.items()
        )
        return f"{type(self).__name__}({args})"

    def program_key(self) -> tuple[Any, ...]:
        """What a compiled program of this system closes over besides its ``values``
        (``phbench.programs``): its class; the parameter values are traced."""
        return (type(self),)

    def with_values(self, values: Mapping[str, Array]) -> System:
        """This system with every parameter replaced by its entry in ``values``.

        This is how the core traces parameter values into a compiled program
        (``phbench.programs``): each value is a backend array, a scalar for one plant or
        of shape (P,) for a batch of P plants paired with a batch of P states. The four pH
        functions combine parameters with per-state quantities such as ``q[:, i]`` (P,)
        elementwise, so a (P,) value meets its own state; ``phbench check-plugin`` checks
        that a system does. The values are not checked again: they come from constructed
        systems, whose constructor checked them.
        """
        missing = sorted(set(self.parameters) - set(values))
        if missing:
            raise PhbenchError(f"system {self.name!r}: no value for parameter {missing[0]!r}")
        bound = copy.copy(self)
        bound.values = {key: values[key] for key in self.parameters}
        for key, value in bound.values.items():
            setattr(bound, key, value)
        return bound

    @classmethod
    def sample_parameters(cls, rng: np.random.Generator) -> dict[str, float]:
        """Draw every parameter that has a distribution from U(low, high); others default."""
        return {
            key: float(rng.uniform(spec.low, spec.high)) if spec.has_distribution else spec.default
            for key, spec in cls.parameters.items()
        }

    def sample_plant(self, rng: np.random.Generator) -> dict[str, float]:
        """One plant around this one: every parameter with a distribution drawn from
        U(low, high) (``sample_parameters``), the others at this instance's values."""
        drawn = self.sample_parameters(rng)
        return {
            key: drawn[key] if spec.has_distribution else self.values[key]
            for key, spec in self.parameters.items()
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
