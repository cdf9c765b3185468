"""The states of D on which sublevel sets of H_d are split, behind one interface.

``cover_of`` picks the sublevel states that ``phbench.certify.domain`` describes, at most
``DomainSettings.states`` of them:

- ``LatticeCover``: the uniform lattice, L points per axis in all 2n dimensions, components
  face-adjacent (``phbench.certify.sublevel``); a share of its nodes is the share of a grid.
- ``ScatteredCover``: S quasi-random points of D. In unit coordinates u = (x - low) / (high
  - low) (u in [0, 1]^d, d = 2n), each point is joined to its k = 2d nearest points (the
  lattice's count of face neighbours; Euclidean in u, ``scipy.spatial.cKDTree``), the graph
  made symmetric; the components of {H_d <= c} are the connected components of the graph
  restricted to the points with H_d <= c (``scipy.sparse.csgraph``). A point stands for a
  cube of side h = S^(-1/d) in u, so the points within h / 2 of a face of the unit cube
  form D's boundary (as the face nodes of a lattice of spacing h). A share of its points
  is a Monte Carlo estimate of a share of D's volume in (q, qdot) (``share_note``).

Every cover has ``coordinates`` (S, 2n) in (q, qdot) and ``nearest``, ``component``,
``largest_inside_level`` and ``members`` with the meaning of the functions of
``phbench.certify.sublevel`` (``members``: H_d(z) <= c and the nearest state in the
component grown by one neighbour).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from phbench.certify.domain import (
    Domain,
    DomainSettings,
    component_lattice,
    lattice_fits,
    sublevel_samples,
)
from phbench.certify.sublevel import (
    bisect_level,
    component,
    largest_inside_level,
    members,
    nearest_nodes,
)


class Cover(Protocol):
    """States of D with a neighbourhood, on which sublevel sets are split."""

    coordinates: np.ndarray

    @property
    def share_note(self) -> str:
        """What a share of these states is ("" for a lattice's share of nodes)."""
        ...

    def nearest(self, coordinates: np.ndarray) -> np.ndarray:
        """Index of the state nearest each (q, qdot) row (B, 2n), (B,)."""
        ...

    def component(self, values: np.ndarray, seed: int, level: float) -> np.ndarray:
        """Mask (S,) of the component of {values <= level} holding state ``seed``."""
        ...

    def largest_inside_level(self, values: np.ndarray, seed: int) -> float:
        """The largest level whose component of the seed stays off D's boundary."""
        ...

    def members(
        self, mask: np.ndarray, coordinates: np.ndarray, energies: np.ndarray, level: float
    ) -> np.ndarray:
        """Whether (q, qdot) rows (B, 2n) with H_d ``energies`` (B,) lie in ``mask``, (B,)."""
        ...


def cover_of(domain: Domain, settings: DomainSettings) -> Cover:
    """The lattice when it has at most ``settings.states`` nodes, else that many Halton
    points of D."""
    if lattice_fits(domain, settings):
        nodes, points = component_lattice(domain, settings)
        return LatticeCover(domain, points, nodes)
    return ScatteredCover(domain, sublevel_samples(domain, settings))


@dataclass(frozen=True)
class LatticeCover:
    """The lattice of ``points`` per axis over D, its nodes ``coordinates`` (points^(2n),
    2n) in C order (``phbench.certify.domain.lattice``; ``phbench.certify.sublevel``)."""

    domain: Domain
    points: int
    coordinates: np.ndarray = field(repr=False)

    @property
    def share_note(self) -> str:
        return ""

    def nearest(self, coordinates: np.ndarray) -> np.ndarray:
        return nearest_nodes(self.domain, self.points, coordinates)

    def component(self, values: np.ndarray, seed: int, level: float) -> np.ndarray:
        return component(values, self.points, seed, level)

    def largest_inside_level(self, values: np.ndarray, seed: int) -> float:
        return largest_inside_level(values, self.points, seed)

    def members(
        self, mask: np.ndarray, coordinates: np.ndarray, energies: np.ndarray, level: float
    ) -> np.ndarray:
        return members(mask, self.points, self.domain, coordinates, energies, level)


class ScatteredCover:
    """Scattered ``coordinates`` (S, 2n) of D with their k-d ``tree`` and neighbour graph
    ``adjacency`` (S, S) in unit coordinates, and the ``boundary`` mask (S,) (see the
    module)."""

    def __init__(self, domain: Domain, coordinates: np.ndarray) -> None:
        self.domain, self.coordinates = domain, coordinates
        unit = self._unit(coordinates)
        self.tree = cKDTree(unit)
        self.adjacency = neighbour_graph(self.tree, unit)
        self.boundary = boundary_layer(unit)

    @property
    def share_note(self) -> str:
        return f"share estimated over {len(self.coordinates)} quasi-random states of D"

    def _unit(self, coordinates: np.ndarray) -> np.ndarray:
        """Rows (B, 2n) in unit coordinates of D; a non-finite entry set to 0."""
        unit = (coordinates - self.domain.low) / (self.domain.high - self.domain.low)
        return np.where(np.isfinite(unit), unit, 0.0)

    def nearest(self, coordinates: np.ndarray) -> np.ndarray:
        return self.tree.query(self._unit(coordinates))[1]

    def component(self, values: np.ndarray, seed: int, level: float) -> np.ndarray:
        mask = np.zeros(len(values), dtype=bool)
        if not values[seed] <= level:
            return mask
        below = np.flatnonzero(values <= level)
        _, labels = connected_components(
            self.adjacency[below][:, below], directed=False, return_labels=True
        )
        own = labels[np.searchsorted(below, seed)]
        mask[below[labels == own]] = True
        return mask

    def largest_inside_level(self, values: np.ndarray, seed: int) -> float:
        def touches(level: float) -> bool:
            return bool((self.component(values, seed, level) & self.boundary).any())

        return bisect_level(values, seed, touches)

    def members(
        self, mask: np.ndarray, coordinates: np.ndarray, energies: np.ndarray, level: float
    ) -> np.ndarray:
        grown = mask | (self.adjacency @ mask.astype(np.int64) > 0)
        inside = self.domain.contains(coordinates)
        return inside & (energies <= level) & grown[self.nearest(coordinates)]


def neighbour_graph(tree: cKDTree, unit: np.ndarray) -> sparse.csr_array:
    """Symmetric adjacency (S, S) joining each point of ``unit`` (S, d) to its 2d nearest."""
    count = len(unit)
    k = min(2 * unit.shape[1], count - 1)
    _, indices = tree.query(unit, k=k + 1)
    rows = np.repeat(np.arange(count), k)
    columns = indices[:, 1:].ravel()
    ones = np.ones(len(rows), dtype=np.int8)
    directed = sparse.csr_array((ones, (rows, columns)), shape=(count, count))
    return ((directed + directed.T) > 0).astype(np.int8).tocsr()


def boundary_layer(unit: np.ndarray) -> np.ndarray:
    """Mask (S,) of the points of ``unit`` (S, d) within h / 2 of a face, h = S^(-1/d)."""
    margin = 0.5 * len(unit) ** (-1.0 / unit.shape[1])
    return np.minimum(unit, 1.0 - unit).min(axis=1) < margin
