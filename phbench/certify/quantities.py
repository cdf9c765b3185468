"""Pointwise quantities of the stability analysis (paper Lemmas 1-3, Theorem 1, A1-A5).

For a passivity-based controller with parameters phi designed on the model theta (its
``design`` ``PortHamiltonian``) and the TRUE plant, at states z (B, 2n) = (q, p) and a time t:

- u = u_phi(t, z), computed on the design model (as the controller runs on the plant);
- the closed-loop damping on the momenta, R_d = D(q) + g(q) K(t, z) g(q)^T (B, n, n),
  with K the controller's injected damping (``Controller.injected_damping``, computed on the
  design model) and D, g of the model at hand; grad H_d^T (R + G K G^T) grad H_d =
  (dH_d/dp)^T R_d (dH_d/dp) because R and G act on the momenta only (W);
- ``xi``: [dH_d/dt + grad H_d^T (R + G K G^T) grad H_d]_+ on the TRUE plant with the true
  H_d = H + V* (``Controller.desired_energy`` on the plant) and dH_d/dt = grad H_d . f(z, u):
  Theorem 1's residual (W); zero where the plant is the model and fully actuated (Lemma 1);
- ``eps_diss``: [rho ||z - z_d||^2 - grad H_d^T (R + G K G^T) grad H_d]_+ on the design
  model, z_d its equilibrium: Assumption A5's residual (W);
- ``eps``, ``eps_G``, ``eps_R``: ||f_theta(z, u) - f(z, u)||, ||g_theta - g||_2 and
  ||D_theta - D||_2 (A1-A2), with G = (0, g) and R = blockdiag(0, D);
- ``k_min``: the smallest eigenvalue of (K + K^T) / 2 (N m s/rad for torque inputs).

||z - z_d|| wraps the periodic coordinates to (-pi, pi] (units mixed, as in the paper).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from phbench.control_helpers import periodic_flags, wrap_error
from phbench.controller import Controller
from phbench.core import PortHamiltonian
from phbench.system import Task

Array = Any


@dataclass(frozen=True)
class Closed:
    """A controller in closed loop: parameters (backend arrays) designed on ``design``."""

    controller: Controller
    params: Any
    design: PortHamiltonian
    task: Task

    def control(self, t: float, z: Array) -> Array:
        return self.controller.control(t, z, self.params, self.design, self.task)

    def desired_energy(self, model: PortHamiltonian, z: Array) -> Array:
        """H_d (B,) in J built on ``model`` (its H, and the controller's shaping)."""
        return self.controller.desired_energy(z, self.params, model, self.task)

    def injected_damping(self, t: float, z: Array) -> Array:
        return self.controller.injected_damping(t, z, self.params, self.design, self.task)


def distance(model: PortHamiltonian, z: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """||z - centre|| (B,) with the periodic coordinates of q wrapped."""
    difference = wrap_error(np, z - centre[None, :], periodic_flags(model))
    return np.linalg.norm(difference, axis=-1)


def closed_loop_damping(model: PortHamiltonian, z: Array, gains: Array) -> Array:
    """R_d = D(q) + g K g^T (B, n, n) of ``model`` for injected damping ``gains`` (B, m, m)."""
    xp = model.xp
    q, _ = model.split(z)
    g = model.system.input_matrix(xp, q)
    return model.system.damping(xp, q) + g @ gains @ xp.matrix_transpose(g)


def dissipated_power(
    model: PortHamiltonian, closed: Closed, z: Array, gains: Array
) -> tuple[Array, Array]:
    """((dH_d/dp)^T R_d (dH_d/dp) (B,) in W, grad H_d (B, 2n)), H_d and R_d on ``model``."""
    grad = model.backend.grad(lambda x: closed.desired_energy(model, x), z)
    _, momentum_part = model.split(grad)
    damping = closed_loop_damping(model, z, gains)
    power = model.xp.sum(momentum_part * (damping @ momentum_part[:, :, None])[:, :, 0], axis=-1)
    return power, grad


@dataclass(frozen=True)
class Pointwise:
    """The quantities of the module at B states and one time, numpy arrays (B,)."""

    xi: np.ndarray
    eps_diss: np.ndarray
    eps: np.ndarray
    eps_g: np.ndarray
    eps_r: np.ndarray
    k_min: np.ndarray


def pointwise(
    closed: Closed,
    plant: PortHamiltonian,
    t: float,
    z: Array,
    design_equilibrium: np.ndarray,
    rho: float,
) -> Pointwise:
    """Every quantity of the module at states z (B, 2n) of the plant's backend and time t."""
    design, backend = closed.design, plant.backend
    xp = plant.xp
    q, _ = plant.split(z)
    u = closed.control(t, z)
    gains = closed.injected_damping(t, z)
    true_flow = plant.dynamics(z, u)
    true_power, true_grad = dissipated_power(plant, closed, z, gains)
    rate = xp.sum(true_grad * true_flow, axis=-1)
    design_power, _ = dissipated_power(design, closed, z, gains)
    states = backend.to_numpy(z)
    decay = rho * distance(design, states, design_equilibrium) ** 2
    symmetric = 0.5 * (gains + xp.matrix_transpose(gains))
    g_error = design.system.input_matrix(xp, q) - plant.system.input_matrix(xp, q)
    d_error = design.system.damping(xp, q) - plant.system.damping(xp, q)
    numpy = backend.to_numpy
    return Pointwise(
        xi=np.maximum(numpy(rate + true_power), 0.0),
        eps_diss=np.maximum(decay - numpy(design_power), 0.0),
        eps=np.linalg.norm(numpy(design.dynamics(z, u) - true_flow), axis=-1),
        eps_g=np.linalg.norm(numpy(g_error), ord=2, axis=(-2, -1)),
        eps_r=np.linalg.norm(numpy(d_error), ord=2, axis=(-2, -1)),
        k_min=np.linalg.eigvalsh(numpy(symmetric))[:, 0],
    )
