"""``oes``: the optimal energy-shaping EB-PBC of the paper (eqs. u-theta-f, u-theta-f-theta).

With the added potential V*(q) and the injected damping K*(t, z) >= kappa I,

    u = -G^+ F^T grad_z V*(q) - K*(t, z) g^T dH/dp,     H_d = H + V*,

computed from the model's own F, G and H (``ph``), G^+ = (G^T G)^-1 G^T. Because
grad_z V* = (dV*/dq, 0) and F^T = [[0, -I], [I, -D]], F^T grad_z V* = (0, dV*/dq), so with
G = (0, g) the shaping term reduces to -(g^T g)^-1 g^T dV*/dq (tested). On a fully
actuated model (g invertible, the matching PDE eq. pde-constraints holds) the closed loop is
z' = F_d grad H_d with F_d = F - G K* G^T (eq. closed-loop-Fd), hence (Lemma 1)

    dH_d/dt = -dH/dp^T (D + g K* g^T) dH/dp <= 0.

Networks (units: V* in J, K* in N m s/rad for torque inputs):

- V*: n -> 64 softplus -> 64 softplus -> 64 tanh -> 1 (linear output); periodic q_i enter
  as (cos q_i, sin q_i);
- K*, diagonal (m x m, m = n for the built-in systems): ``tz`` (2n + 1) -> 64 softplus ->
  64 softplus -> m softplus, input (q, p, t); ``z`` the same without t; ``constant`` one
  softplus per input channel; K* = kappa I + diag(softplus(.)).

Both last layers start at zero: V* = 0 and K* = (kappa + log 2) I, i.e. training starts from
the natural dynamics with damping injection only.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench import hookimpl
from phbench.controller import (
    Controller,
    configuration_features,
    configuration_width,
    left_pseudo_inverse_apply,
    periodic_flags,
    state_features,
    state_width,
)
from phbench.core import PortHamiltonian
from phbench.nn import activation, mlp_apply, mlp_init
from phbench.system import Task

Array = Any
POTENTIAL_ACTIVATIONS = ("softplus", "softplus", "tanh", "linear")
DAMPING_ACTIVATIONS = ("softplus", "softplus", "softplus")


class OptimalEnergyShaping(Controller):
    name = "oes"
    passive = True

    def init_params(self, rng: np.random.Generator, ph: PortHamiltonian, task: Task) -> Any:
        periodic = periodic_flags(ph)
        width = self.settings.hidden
        potential = mlp_init(
            rng, [configuration_width(periodic), width, width, width, 1], zero_last=True
        )
        if self.settings.damping == "constant":
            damping: Any = {"raw": np.zeros(ph.m)}
        else:
            inputs = state_width(periodic, with_time=self.settings.damping == "tz")
            damping = mlp_init(rng, [inputs, width, width, ph.m], zero_last=True)
        return {"potential": potential, "damping": damping}

    def added_potential(self, q: Array, params: Any, ph: PortHamiltonian) -> Array:
        """V*(q), shape (B,), in J."""
        features = configuration_features(ph.xp, q, periodic_flags(ph))
        return mlp_apply(ph.xp, params["potential"], features, POTENTIAL_ACTIVATIONS)[:, 0]

    def damping_gains(self, t: Array, z: Array, params: Any, ph: PortHamiltonian) -> Array:
        """The diagonal of K*(t, z) >= kappa, shape (B, m)."""
        xp = ph.xp
        if self.settings.damping == "constant":
            raw = params["damping"]["raw"] * xp.ones_like(z[:, :1])
            return self.settings.kappa + activation(xp, "softplus", raw)
        time = t if self.settings.damping == "tz" else None
        features = state_features(xp, time, z, periodic_flags(ph))
        return self.settings.kappa + mlp_apply(xp, params["damping"], features, DAMPING_ACTIVATIONS)

    def control(self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        xp = ph.xp
        q, p = ph.split(z)
        dvs_dq = ph.backend.grad(lambda x: self.added_potential(x, params, ph), q)
        grad_vs = xp.concat([dvs_dq, xp.zeros_like(p)], axis=-1)
        f_transpose = xp.matrix_transpose(ph.system_matrix(q))
        shaping = -left_pseudo_inverse_apply(
            xp, ph.full_input_matrix(q), (f_transpose @ grad_vs[:, :, None])[:, :, 0]
        )
        return shaping - self.damping_gains(t, z, params, ph) * ph.passive_output(z)

    def desired_energy(self, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        """H_d = H + V*, shape (B,), in J."""
        q, _ = ph.split(z)
        return ph.hamiltonian(z) + self.added_potential(q, params, ph)


@hookimpl
def phbench_controllers() -> list[type[Controller]]:
    return [OptimalEnergyShaping]
