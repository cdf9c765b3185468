"""``pd_plus``: potential compensation plus PD control, per-joint gains.

    u = g(q)^-1 (dV/dq(q) - Kp (q - q*) - Kd qdot),   Kp = diag(e^log_kp), Kd = diag(e^log_kd)

with the model's own V and g (``ph``); q - q* is wrapped in the periodic coordinates. With
pdot = -dV/dq - D qdot + g u this leaves pdot = -Kp (q - q*) - (Kd + D) qdot: the natural
potential is cancelled and replaced by 1/2 (q - q*)^T Kp (q - q*), so

    H_d = 1/2 p^T M^-1 p + 1/2 (q - q*)^T Kp (q - q*),   dH_d/dt = -qdot^T (D + Kd) qdot <= 0.

The paper (Section 5) prints u = -mgr sin q - kq + kp (q - q*) - kd qdot, with the signs of
the compensation and of the proportional term flipped; the law above is the one that
swings up (seed README, known typos). The gains are positive by the exp parametrization;
units N m/rad and N m s/rad for torque inputs. Needs m = n (g invertible).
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
    potential_gradient,
    target_error,
)

Array = Any


class PDPlus(GainController):
    name = "pd_plus"

    def control(self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        xp = ph.xp
        q, _ = ph.split(z)
        error = target_error(xp, ph, q, task)
        torque = (
            potential_gradient(ph, q)
            - xp.exp(params["log_kp"]) * error
            - xp.exp(params["log_kd"]) * ph.velocity(z)
        )
        g = ph.system.input_matrix(xp, q)
        return xp.linalg.solve(g, torque[:, :, None])[:, :, 0]

    def injected_damping(
        self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
    ) -> Array:
        """K = g^-1 Kd g^-T, (B, m, m): the joint damping Kd qdot seen at the input port
        (g K g^T = Kd), Kd = diag(e^log_kd)."""
        xp = ph.xp
        q, _ = ph.split(z)
        g_inv = xp.linalg.inv(ph.system.input_matrix(xp, q))
        gains = diagonal_matrices(xp, xp.exp(params["log_kd"]) * xp.ones_like(q))
        return g_inv @ gains @ xp.matrix_transpose(g_inv)


@hookimpl
def phbench_controllers() -> list[type[Controller]]:
    return [PDPlus]
