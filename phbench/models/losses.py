"""Per-sample losses of a learned pH model on observed data, and the state conversions.

The model's state is z_theta = (q, p_theta). Observed data (``phbench.models.data``) is
either (q, p) (``momentum``: the model state is the observation) or (q, qdot)
(``velocity``: p_theta = M_theta(q) qdot, and the model's output is mapped back through
qdot = M_theta^-1(q) p_theta).

- Derivative matching, per sample: || zdot - zdot_theta(z, u) ||^2 with zdot_theta the
  observed-coordinate rate of f_theta (for ``velocity``: (qdot, qddot), see
  ``phbench.models.data.observe``). Shapes: z, zdot (B, 2n), u (B, m) -> (B,).
- Multi-step rollout, per window: (1/K) sum_k || z(t_k) - z_theta(t_k) ||^2 over k = 1..K,
  z_theta from z(t_0) through K steps of the ODE solver, the input u(t_k) held over each
  step. Shapes: z (B, K+1, 2n), u (B, K, m) -> (B,).
"""

from __future__ import annotations

from typing import Any

from phbench.backend import Method
from phbench.core import PortHamiltonian
from phbench.models.data import observe

Array = Any


def model_state(ph: PortHamiltonian, z: Array, observation: str) -> Array:
    """Observed z (B, 2n) -> the model's state (q, p_theta) (B, 2n)."""
    if observation == "momentum":
        return z
    q, qdot = ph.split(z)
    return ph.state(q, qdot)


def observed_state(ph: PortHamiltonian, z: Array, observation: str) -> Array:
    """The model's state (B, 2n) -> observed coordinates (B, 2n)."""
    if observation == "momentum":
        return z
    q, _ = ph.split(z)
    return ph.xp.concat([q, ph.velocity(z)], axis=-1)


def derivative_loss(
    ph: PortHamiltonian, z: Array, zdot: Array, u: Array, observation: str
) -> Array:
    """|| zdot - zdot_theta ||^2 per sample, (B,)."""
    state = model_state(ph, z, observation)
    _, rate = observe(ph, state, ph.dynamics(state, u), observation)
    return ph.xp.sum((zdot - rate) ** 2, axis=-1)


def rollout_loss(
    ph: PortHamiltonian, z: Array, u: Array, dt: float, observation: str, method: Method
) -> Array:
    """Mean over the window of || z(t_k) - z_theta(t_k) ||^2 per window, (B,)."""

    def field(t: Array, state: Array, inputs: Array) -> Array:
        return ph.dynamics(state, inputs)

    state = model_state(ph, z[:, 0], observation)
    steps = u.shape[1]
    total = 0.0
    for k in range(steps):
        state = ph.backend.odeint(field, state, [0.0, dt], args=u[:, k], method=method)[-1]
        error = z[:, k + 1] - observed_state(ph, state, observation)
        total = total + ph.xp.sum(error**2, axis=-1)
    return total / steps
