"""Task costs of policy optimization (paper eqs. policy_cost, policy-cost-full,
swing_up_cost and diss_regu).

For a batch of N rollouts z_t (2n state coordinates) under u_t (m inputs), with the state
error e = z_T - z* (q-part wrapped to (-pi, pi] in the periodic coordinates only), the
task declares one of two costs (``Task.cost``):

- ``likelihood`` (the paper's regulation cost, eq. policy-cost-full): the negative
  log-likelihood of z_T under the target distribution N(z*, sigma^2 I), plus the L1 effort,

      l = mean_i [ |e_i|^2 / (2 sigma^2) + n log(2 pi sigma^2) ] + eta mean_i int |u|_1 dt

  (2n coordinates, so the Gaussian normaliser is (2n / 2) log(2 pi sigma^2));
- ``quadratic`` (the paper's swing-up cost, eq. swing_up_cost): a quadratic terminal cost
  plus the quadratic effort,

      l = mean_i e_i^T Q e_i + eta mean_i int |u|^2 dt,   Q = diag(100 I_n, 10 I_n)

  on (q, p). The paper prints (z_0 - z*)^T Q (z_0 - z*); the terminal state z_T is meant
  (z_0 does not depend on the policy).
- dissipation regularizer (eq. diss_regu), for passive controllers:

      L_diss = lambda_diss mean_z ReLU(dH_d/dt(z) + rho |z - z*|^2)

  over the states z of the rollouts (every saved time of every trajectory).

Defaults: eta = 1e-3, sigma^2 = 1e-3, lambda_diss = 1, rho = 1e-3 (paper Section 5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from phbench.control_helpers import periodic_flags, wrap_error
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.system import Task

Array = Any


@dataclass(frozen=True)
class CostSettings:
    """Attributes:
    eta: weight of the effort integral (s^-1 (N m)^-2 for swing-up torques).
    sigma2: variance of the regulation target distribution.
    q_weight, p_weight: the diagonal of Q per joint for swing-up.
    dissipation: whether to add the dissipation regularizer (passive controllers only).
    lambda_diss: its weight.
    rho: the dissipation rate it enforces away from z*.
    """

    eta: float = 1e-3
    sigma2: float = 1e-3
    q_weight: float = 100.0
    p_weight: float = 10.0
    dissipation: bool = True
    lambda_diss: float = 1.0
    rho: float = 1e-3

    def __post_init__(self) -> None:
        if self.eta < 0 or self.lambda_diss < 0 or self.rho < 0:
            raise PhbenchError("eta, lambda_diss and rho must be >= 0")
        if not self.sigma2 > 0:
            raise PhbenchError(f"sigma^2 must be positive, got {self.sigma2!r}")


def state_error(ph: PortHamiltonian, z: Array, task: Task) -> Array:
    """z - z*, shape (B, 2n), the q-part wrapped in the periodic coordinates only."""
    target = ph.backend.asarray(task.target_state())
    return wrap_error(ph.xp, z - target, periodic_flags(ph))


def running_cost(xp: Any, task: Task, u: Array) -> Array:
    """The effort integrand, shape (B,): |u|_1 (``likelihood`` cost) or |u|^2 (``quadratic``)."""
    if task.cost == "likelihood":
        return xp.sum(xp.abs(u), axis=-1)
    return xp.sum(u**2, axis=-1)


def terminal_cost(ph: PortHamiltonian, z_final: Array, task: Task, settings: CostSettings) -> Array:
    """The terminal cost per trajectory, shape (B,)."""
    xp = ph.xp
    error = state_error(ph, z_final, task)
    if task.cost == "likelihood":
        normaliser = ph.n * math.log(2 * math.pi * settings.sigma2)
        return xp.sum(error**2, axis=-1) / (2 * settings.sigma2) + normaliser
    weights = np.concatenate([np.full(ph.n, settings.q_weight), np.full(ph.n, settings.p_weight)])
    return xp.sum(ph.backend.asarray(weights) * error**2, axis=-1)


def dissipation_excess(rate: Array, error: Array, xp: Any, settings: CostSettings) -> Array:
    """ReLU(dH_d/dt + rho |z - z*|^2) per state, shape (B,) (J/s).

    ``rate`` is dH_d/dt (B,), ``error`` is z - z* (B, 2n).
    """
    excess = rate + settings.rho * xp.sum(error**2, axis=-1)
    return xp.maximum(excess, xp.zeros_like(excess))
