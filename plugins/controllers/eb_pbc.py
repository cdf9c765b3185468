"""``eb_pbc``: the standard EB-PBC baseline, per-joint gains (paper Section 5, 2-link study).

Cancel the natural potential, impose a quadratic one at q* and inject constant damping on
the passive output y = g^T dH/dp (eqs. u-EB and u-DI with H_a = -V + 1/2 e^T Kp e):

    u = g^+ (dV/dq - Kp (q - q*)) - Kd g^T dH/dp,   g^+ = (g^T g)^-1 g^T,

Kp = diag(e^log_kp) (n x n), Kd = diag(e^log_kd) (m x m), with the model's own V, g and H;
q - q* is wrapped in the periodic coordinates. On a fully actuated model

    H_d = 1/2 p^T M^-1 p + 1/2 (q - q*)^T Kp (q - q*),
    dH_d/dt = -dH/dp^T (D + g Kd g^T) dH/dp <= 0.

It differs from ``pd_plus`` only where g is not the identity (damping on y instead of
qdot, g^+ instead of g^-1). Needs m = n (the matching PDE).
"""

from __future__ import annotations

from typing import Any

from phbench import (
    Controller,
    GainController,
    PortHamiltonian,
    Task,
    diagonal_matrices,
    hookimpl,
    left_pseudo_inverse_apply,
    potential_gradient,
    target_error,
)

Array = Any


class StandardEBPBC(GainController):
    name = "eb_pbc"

    def control(self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        xp = ph.xp
        q, _ = ph.split(z)
        error = target_error(xp, ph, q, task)
        shaping = potential_gradient(ph, q) - xp.exp(params["log_kp"]) * error
        g = ph.system.input_matrix(xp, q)
        injection = xp.exp(params["log_kd"]) * ph.passive_output(z)
        return left_pseudo_inverse_apply(xp, g, shaping) - injection

    def injected_damping(
        self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
    ) -> Array:
        """K = Kd = diag(e^log_kd), (B, m, m): damping injected on the passive output."""
        gains = ph.xp.exp(params["log_kd"]) * ph.xp.ones_like(z[:, : ph.m])
        return diagonal_matrices(ph.xp, gains)


@hookimpl
def phbench_controllers() -> list[type[Controller]]:
    return [StandardEBPBC]
