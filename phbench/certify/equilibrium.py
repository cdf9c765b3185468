"""The equilibrium of H_d nearest the target and its local shape.

z_d is found by local minimization of H_d from z* (``scipy.optimize.minimize``, BFGS with
the backend's autodiff gradient, float64). Its Hessian is the central difference of that
gradient, step ``HESSIAN_STEP`` per coordinate, symmetrised; z_d is a strict local minimum
iff its smallest eigenvalue exceeds ``STRICT_TOLERANCE`` times the largest absolute one (at
least 1), so that a zero eigenvalue computed as a rounding error of the difference (about
1e-11 relative in float64) is no minimum. For a quadratic H_d (the gain controllers on a
model with a constant M) the difference is exact up to rounding. Where BFGS starts at a
stationary point of H_d that is no minimum (z* a saddle of H_d: the gradient vanishes
there) it stays there, and the Hessian shows it.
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
STRICT_TOLERANCE = 1e-8


@dataclass(frozen=True)
class Equilibrium:
    """z_d (2n,), ||grad H_d(z_d)||, the Hessian eigenvalues (2n,) ascending, H_d(z_d) (J)."""

    state: np.ndarray
    gradient_norm: float
    eigenvalues: np.ndarray
    energy: float

    @property
    def strict_minimum(self) -> bool:
        """lambda_min > ``STRICT_TOLERANCE`` max(1, |lambda|_max) (see the module)."""
        scale = max(1.0, float(np.abs(self.eigenvalues).max()))
        return bool(self.eigenvalues[0] > STRICT_TOLERANCE * scale)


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
