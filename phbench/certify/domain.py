"""The domain D of a certificate and its reproducible samples.

D is the box of the task's initial states in (q, qdot): q_i in ``q_box``, qdot_i in
``qdot_box`` per coordinate (rad, rad/s; a coordinate the task fixes is widened to its
value +- 1, ``phbench.system.FIXED_SPAN``, so that D keeps its dimension), mapped to
z = (q, M(q) qdot) by the model (for a constant M it is a box in z). Two sample sets cover it:

- ``samples``: where maxima and minima are taken. For n = 1 a uniform grid of
  ``grid_points`` x ``grid_points`` (q, qdot) points; for n >= 2 a scrambled Halton sequence
  (``scipy.stats.qmc``, seeded) of ``quasi_random`` points in the 2n-dimensional box.
  A5's residual is also maximized (``rest_samples``) at the resting state of D farthest
  from the equilibrium z_d: for an H_d with dH_d/dp = M^-1 p (every built-in passive
  controller) the dissipated power vanishes at p = 0, so the residual there is
  rho ||q - q_d||^2, the largest over D's resting slice; a quasi-random set misses that
  slice (qdot = 0 exactly), which the n = 1 grid holds.
- the states on which sublevel sets are split into connected components
  (``phbench.certify.cover``), at most ``states`` of them: the uniform grid of
  ``lattice_points`` per axis in all 2n dimensions (for n = 1 the sample grid itself) when
  it has at most ``states`` nodes (n = 1, 2 at the defaults: 201^2 and 15^4), else
  ``states`` points of a scrambled Halton sequence (``sublevel_samples``).

Times t (s) for time-varying controllers: ``times`` equally spaced values in [0, horizon].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from phbench.errors import PhbenchError
from phbench.system import Task

#: the fewest states the sublevel sets may be split on
MIN_STATES = 16


@dataclass(frozen=True)
class DomainSettings:
    """Attributes:
    q_box, qdot_box: the box (low, high) per coordinate; None: the task's initial box.
    grid_points: points per axis of the n = 1 sample grid.
    quasi_random: Halton samples for n >= 2.
    lattice_points: points per axis of the component lattice for n >= 2.
    states: the most states the sublevel sets are split on: the lattice when it has at most
        this many nodes, else this many Halton points (memory and time grow with it).
    times: sampled times in [0, horizon] (1: t = 0 only).
    horizon: the controller's training horizon T (s).
    seed: seed of the scrambled Halton sequences.
    """

    q_box: tuple[float, float] | None = None
    qdot_box: tuple[float, float] | None = None
    grid_points: int = 201
    quasi_random: int = 32_768
    lattice_points: int = 15
    states: int = 65_536
    times: int = 7
    horizon: float = 3.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.grid_points < 3 or self.lattice_points < 3:
            raise PhbenchError("grid_points and lattice_points must be >= 3")
        if self.quasi_random < 1 or self.times < 1:
            raise PhbenchError("quasi_random and times must be >= 1")
        if self.states < MIN_STATES:
            raise PhbenchError(f"states must be >= {MIN_STATES}, got {self.states!r}")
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


def halton(domain: Domain, count: int, seed: int) -> np.ndarray:
    """``count`` points of the scrambled Halton sequence of ``seed`` in D, (count, 2n)."""
    sequence = qmc.Halton(d=2 * domain.n, scramble=True, seed=seed)
    return qmc.scale(sequence.random(count), domain.low, domain.high)


def samples(domain: Domain, settings: DomainSettings) -> np.ndarray:
    """The (q, qdot) grid (n = 1) or Halton points (n >= 2) of the module, (S, 2n)."""
    if domain.n == 1:
        return lattice(domain, settings.grid_points)
    return halton(domain, settings.quasi_random, settings.seed)


def rest_samples(domain: Domain, centre: np.ndarray, periodic: tuple[bool, ...]) -> np.ndarray:
    """The resting states where ``eps_diss`` is also maximized, (R, 2n): for n >= 2 the one
    farthest from ``centre`` (``farthest_at_rest``); for n = 1 none (the grid holds the
    resting slice)."""
    if domain.n == 1:
        return np.empty((0, 2))
    return farthest_at_rest(domain, centre, periodic)[None]


def farthest_at_rest(domain: Domain, centre: np.ndarray, periodic: tuple[bool, ...]) -> np.ndarray:
    """(q, qdot) (2n,): q in D's q-box farthest from ``centre`` (q, p) (2n,) in the distance
    of ``phbench.certify.quantities.distance`` (periodic q_i wrapped to (-pi, pi]), and
    qdot = 0 (clipped into D's qdot-box), so p = 0. The squared distance is a sum over the
    coordinates, so each q_i is maximized alone (``_farthest``)."""
    n = domain.n
    flags = tuple(periodic) + (False,) * (n - len(periodic))
    q = [_farthest(domain.low[i], domain.high[i], float(centre[i]), flags[i]) for i in range(n)]
    qdot = np.clip(0.0, domain.low[n:], domain.high[n:])
    return np.concatenate([np.asarray(q, dtype=float), qdot])


def _farthest(low: float, high: float, centre: float, periodic: bool) -> float:
    """The q in [low, high] with the largest |q - centre| (wrapped to (-pi, pi] when
    ``periodic``: centre + pi (mod 2 pi) if the interval holds it, else an end)."""
    if periodic:
        opposite = centre + math.pi + 2 * math.pi * math.ceil((low - centre - math.pi) / math.tau)
        if opposite <= high:
            return opposite
        return max((low, high), key=lambda q: abs(math.remainder(q - centre, math.tau)))
    return max((low, high), key=lambda q: abs(q - centre))


def component_lattice(domain: Domain, settings: DomainSettings) -> tuple[np.ndarray, int]:
    """(points (L^(2n), 2n), L): the lattice on which sublevel sets are split."""
    points = lattice_side(domain, settings)
    return lattice(domain, points), points


def lattice_side(domain: Domain, settings: DomainSettings) -> int:
    """L, the component lattice's points per axis: ``grid_points`` for n = 1, else
    ``lattice_points``."""
    return settings.grid_points if domain.n == 1 else settings.lattice_points


def lattice_fits(domain: Domain, settings: DomainSettings) -> bool:
    """Whether the component lattice, L^(2n) nodes, has at most ``states`` of them."""
    return lattice_side(domain, settings) ** (2 * domain.n) <= settings.states


def sublevel_samples(domain: Domain, settings: DomainSettings) -> np.ndarray:
    """``states`` Halton points of D, (states, 2n): the scattered states sublevel sets are
    split on when the lattice does not fit (the maxima's sequence, continued)."""
    return halton(domain, settings.states, settings.seed)


def times(settings: DomainSettings) -> np.ndarray:
    """The sampled times (s), (times,)."""
    return np.linspace(0.0, settings.horizon, settings.times)
