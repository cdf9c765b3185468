"""The domain D of a certificate and its reproducible samples.

D is the box of the task's initial states in (q, qdot): q_i in ``q_box``, qdot_i in
``qdot_box`` per coordinate (rad, rad/s; a coordinate the task fixes is widened to its
value +- 1, ``phbench.system.FIXED_SPAN``, so that D keeps its dimension), mapped to
z = (q, M(q) qdot) by the model (for a constant M it is a box in z). Two sample sets cover it:

- ``samples``: where maxima and minima are taken. For n = 1 a uniform grid of
  ``grid_points`` x ``grid_points`` (q, qdot) points; for n >= 2 a scrambled Halton sequence
  (``scipy.stats.qmc``, seeded) of ``quasi_random`` points in the 2n-dimensional box.
- ``lattice``: a uniform grid of ``lattice_points`` per axis in all 2n dimensions (for n = 1
  the sample grid itself), on which sublevel sets are split into connected components
  (``scipy.ndimage.label``, faces adjacent).

Times t (s) for time-varying controllers: ``times`` equally spaced values in [0, horizon].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from phbench.errors import PhbenchError
from phbench.system import Task


@dataclass(frozen=True)
class DomainSettings:
    """Attributes:
    q_box, qdot_box: the box (low, high) per coordinate; None: the task's initial box.
    grid_points: points per axis of the n = 1 sample grid.
    quasi_random: Halton samples for n >= 2.
    lattice_points: points per axis of the component lattice for n >= 2.
    times: sampled times in [0, horizon] (1: t = 0 only).
    horizon: the controller's training horizon T (s).
    seed: seed of the scrambled Halton sequence.
    """

    q_box: tuple[float, float] | None = None
    qdot_box: tuple[float, float] | None = None
    grid_points: int = 201
    quasi_random: int = 32_768
    lattice_points: int = 15
    times: int = 7
    horizon: float = 3.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.grid_points < 3 or self.lattice_points < 3:
            raise PhbenchError("grid_points and lattice_points must be >= 3")
        if self.quasi_random < 1 or self.times < 1:
            raise PhbenchError("quasi_random and times must be >= 1")
        for name, box in (("q_box", self.q_box), ("qdot_box", self.qdot_box)):
            if box is not None and not box[0] < box[1]:
                raise PhbenchError(f"{name} must be (low, high) with low < high, got {box!r}")


@dataclass(frozen=True)
class Domain:
    """The box D in (q, qdot) coordinates: ``low``, ``high`` of shape (2n,)."""

    low: np.ndarray
    high: np.ndarray

    @property
    def n(self) -> int:
        return len(self.low) // 2

    def contains(self, coordinates: np.ndarray) -> np.ndarray:
        """Whether each (q, qdot) row (B, 2n) lies in the box, (B,)."""
        return np.all((coordinates >= self.low) & (coordinates <= self.high), axis=-1)


def domain_of(task: Task, n: int, settings: DomainSettings) -> Domain:
    """The box of ``settings`` for n coordinates; by default the task's initial-state box
    per coordinate, a fixed coordinate widened (``Task.q_extent``, ``Task.qdot_extent``)."""
    q_low, q_high = _limits(settings.q_box, task.q_extent(), n)
    v_low, v_high = _limits(settings.qdot_box, task.qdot_extent(), n)
    return Domain(np.concatenate([q_low, v_low]), np.concatenate([q_high, v_high]))


def _limits(
    box: tuple[float, float] | None, default: tuple[np.ndarray, np.ndarray], n: int
) -> tuple[np.ndarray, np.ndarray]:
    """(low, high), (n,) each: ``box`` on every coordinate, or ``default``."""
    if box is None:
        return default
    return np.full(n, float(box[0])), np.full(n, float(box[1]))


def axes(domain: Domain, points: int) -> list[np.ndarray]:
    """Equally spaced values per axis, ``points`` each, low and high included."""
    return [np.linspace(lo, hi, points) for lo, hi in zip(domain.low, domain.high, strict=True)]


def lattice(domain: Domain, points: int) -> np.ndarray:
    """All points of the per-axis grid, (points^(2n), 2n), in C order of the axes."""
    mesh = np.meshgrid(*axes(domain, points), indexing="ij")
    return np.stack([axis.ravel() for axis in mesh], axis=-1)


def samples(domain: Domain, settings: DomainSettings) -> np.ndarray:
    """The (q, qdot) samples where maxima are taken (see the module), (S, 2n)."""
    if domain.n == 1:
        return lattice(domain, settings.grid_points)
    sequence = qmc.Halton(d=2 * domain.n, scramble=True, seed=settings.seed)
    unit = sequence.random(settings.quasi_random)
    return qmc.scale(unit, domain.low, domain.high)


def component_lattice(domain: Domain, settings: DomainSettings) -> tuple[np.ndarray, int]:
    """(points (L^(2n), 2n), L): the lattice on which sublevel sets are split."""
    points = settings.grid_points if domain.n == 1 else settings.lattice_points
    return lattice(domain, points), points


def times(settings: DomainSettings) -> np.ndarray:
    """The sampled times (s), (times,)."""
    return np.linspace(0.0, settings.horizon, settings.times)
