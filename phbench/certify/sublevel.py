"""Connected sublevel sets of H_d on the lattice of the domain (``domain.component_lattice``).

For a level c, the set {z in D: H_d(z) <= c} may have several connected components (one per
well of H_d); the certificate concerns the one containing the equilibrium z_d. On the
lattice (L points per axis, 2n axes, values in C order) components are labelled with
face-adjacent neighbours (``scipy.ndimage.label``).

- ``component``: the lattice nodes of the component containing a seed node (empty if the
  seed node is above the level);
- ``largest_inside_level``: the largest c whose component does not touch the boundary of
  the lattice, by bisection on c (the largest sublevel set of H_d inside D);
- ``members``: whether states lie in a component (H_d(z) <= c and their nearest lattice node
  in the component grown by one node, so states between nodes near its edge count).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import ndimage

from phbench.certify.domain import Domain

BISECTIONS = 48


def component(values: np.ndarray, points: int, seed: int, level: float) -> np.ndarray:
    """Boolean mask (L^(2n),) of the component of {values <= level} holding node ``seed``."""
    below = (values <= level).reshape((points,) * _dims(values, points))
    labels, _ = ndimage.label(below)
    flat = labels.ravel()
    if flat[seed] == 0:
        return np.zeros_like(flat, dtype=bool)
    return flat == flat[seed]


def touches_boundary(mask: np.ndarray, points: int) -> bool:
    """Whether the masked nodes include a node on the faces of the lattice."""
    grid = mask.reshape((points,) * _dims(mask, points))
    return any(
        grid.take(0, axis=axis).any() or grid.take(points - 1, axis=axis).any()
        for axis in range(grid.ndim)
    )


def largest_inside_level(values: np.ndarray, points: int, seed: int) -> float:
    """The largest level c with the seed's component of {values <= c} off the boundary.

    Returns ``values[seed]`` when even that touches the boundary (the seed is on a face).
    """
    return bisect_level(
        values, seed, lambda level: touches_boundary(component(values, points, seed, level), points)
    )


def bisect_level(values: np.ndarray, seed: int, touches: Callable[[float], bool]) -> float:
    """The largest level c in [values[seed], max values] with ``touches(c)`` false (whether
    the seed's component of {values <= c} reaches the boundary; monotone in c), by
    ``BISECTIONS`` halvings; ``values[seed]`` when even that touches."""
    low, high = float(values[seed]), float(values.max())
    if touches(low):
        return low
    if not touches(high):
        return high
    for _ in range(BISECTIONS):
        middle = 0.5 * (low + high)
        if touches(middle):
            high = middle
        else:
            low = middle
    return low


def nearest_nodes(domain: Domain, points: int, coordinates: np.ndarray) -> np.ndarray:
    """Flat index of the lattice node nearest each (q, qdot) row (B, 2n), clipped to D; a
    row with a non-finite entry (a diverged episode) maps to an arbitrary node of D."""
    step = (domain.high - domain.low) / (points - 1)
    scaled = np.nan_to_num((coordinates - domain.low) / step, nan=0.0)
    index = np.clip(np.rint(scaled), 0, points - 1).astype(int)
    return np.ravel_multi_index(tuple(index.T), (points,) * coordinates.shape[-1])


def members(
    mask: np.ndarray,
    points: int,
    domain: Domain,
    coordinates: np.ndarray,
    energies: np.ndarray,
    level: float,
) -> np.ndarray:
    """Whether states with (q, qdot) ``coordinates`` (B, 2n) and H_d ``energies`` (B,) lie
    in the component ``mask`` of level ``level``, (B,); a non-finite state lies in none."""
    grown = ndimage.binary_dilation(mask.reshape((points,) * coordinates.shape[-1])).ravel()
    inside = domain.contains(coordinates)
    return inside & (energies <= level) & grown[nearest_nodes(domain, points, coordinates)]


def _dims(flat: np.ndarray, points: int) -> int:
    dims = round(np.log(flat.size) / np.log(points))
    if points**dims != flat.size:
        raise ValueError(f"{flat.size} values are not a lattice of {points} points per axis")
    return dims
