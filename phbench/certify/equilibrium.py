"""The equilibrium of H_d nearest the target and its local shape.

z_d is found by local minimization of H_d from z* (``scipy.optimize.minimize``, BFGS with
the backend's autodiff gradient, float64). Its Hessian is the central difference of that
gradient, step ``HESSIAN_STEP`` per coordinate, symmetrised; z_d is a strict local minimum
iff all eigenvalues are positive. For a quadratic H_d (the gain controllers on a model with
a constant M) the difference is exact up to rounding.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from phbench.core import PortHamiltonian

HESSIAN_STEP = 1e-5
GRADIENT_TOLERANCE = 1e-10


@dataclass(frozen=True)
class Equilibrium:
    """z_d (2n,), ||grad H_d(z_d)||, the Hessian eigenvalues (2n,) ascending, H_d(z_d) (J)."""

    state: np.ndarray
    gradient_norm: float
    eigenvalues: np.ndarray
    energy: float

    @property
    def strict_minimum(self) -> bool:
        return bool(self.eigenvalues[0] > 0)


def equilibrium(
    model: PortHamiltonian, energy: Callable[[Any], Any], start: np.ndarray
) -> Equilibrium:
    """The local minimizer of ``energy`` (a batch function z (B, 2n) -> (B,) on ``model``'s
    backend) nearest ``start`` (2n,), with its gradient norm and Hessian spectrum."""
    backend = model.backend

    def value_and_gradient(z: np.ndarray) -> tuple[float, np.ndarray]:
        point = backend.asarray(z[None, :])
        value = backend.to_numpy(energy(point))[0]
        gradient = backend.to_numpy(backend.grad(energy, point))[0]
        return float(value), gradient.astype(float)

    found = minimize(
        value_and_gradient, start, jac=True, method="BFGS", options={"gtol": GRADIENT_TOLERANCE}
    )
    state = np.asarray(found.x, dtype=float)
    columns = []
    for i in range(len(state)):
        step = np.zeros_like(state)
        step[i] = HESSIAN_STEP
        plus, minus = value_and_gradient(state + step)[1], value_and_gradient(state - step)[1]
        columns.append((plus - minus) / (2 * HESSIAN_STEP))
    hessian = np.stack(columns, axis=-1)
    value, gradient = value_and_gradient(state)
    eigenvalues = np.linalg.eigvalsh(0.5 * (hessian + hessian.T))
    return Equilibrium(state, float(np.linalg.norm(gradient)), eigenvalues, value)
