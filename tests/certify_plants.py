"""Test plugins for the stability certificate (importable as ``certify_plants`` with tests/
on the path), written with the public API of ``phbench`` as a plugin author would.

- ``ThreeCarts``: a 3-DOF plant, three carts on springs to the ground and a light spring
  between neighbours, each pushed by its own force (fully actuated), viscous friction:
  H = sum_i p_i^2 / (2 m_i) + 1/2 k sum_i x_i^2 + 1/2 c sum_i (x_{i+1} - x_i)^2.
- ``DampingInjection``: pure damping injection u = -Kd y, y = g^T dH/dp the passive output,
  Kd = diag(e^log_kd): passive with respect to the plant's own energy, H_d = H (no shaping),
  K = Kd. On a target where H has no minimum (an upright pendulum) H_d has a saddle there.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench import (
    Controller,
    Parameter,
    PortHamiltonian,
    System,
    Task,
    constant_matrix,
    diagonal_matrices,
    diagonal_matrix,
    hookimpl,
)

#: the carts' initial box per coordinate: x_i in [-0.5, 0.5] m, xdot_i in [-0.5, 0.5] m/s
BOX = (-0.5, 0.5)


class ThreeCarts(System):
    """Three carts (m_i kg, x_i m), springs k to the ground and c between neighbours (N/m),
    friction d (N s/m) on each, a force (N) on each: M = diag(m), g = I, D = d I."""

    name = "three_carts"
    n = 3
    m = 3
    angles = (False, False, False)
    periodic = (False, False, False)
    parameters = {
        "mass": Parameter(1.0, "kg", "each cart's mass", 0.8, 1.2, admissible="positive"),
        "stiffness": Parameter(2.0, "N/m", "spring to the ground k", admissible="nonnegative"),
        "coupling": Parameter(0.2, "N/m", "spring between neighbours c", admissible="nonnegative"),
        "friction": Parameter(0.3, "N s/m", "viscous friction d", admissible="nonnegative"),
    }
    tasks = {"hold": Task("hold", (0.0, 0.0, 0.0), BOX, BOX, "bring the carts to rest at 0")}

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [1.0 / self.mass] * 3)

    def potential(self, xp: Any, q: Any) -> Any:
        ground = 0.5 * self.stiffness * xp.sum(q**2, axis=-1)
        between = (q[:, 1] - q[:, 0]) ** 2 + (q[:, 2] - q[:, 1]) ** 2
        return ground + 0.5 * self.coupling * between

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, np.eye(3).tolist())

    def damping(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [self.friction] * 3)


class DampingInjection(Controller):
    """u = -Kd y (B, m), y = g^T M^-1 p; H_d = H, K = Kd = diag(e^log_kd) (N s/m)."""

    name = "damping_injection"
    passive = True
    injects_damping = True

    def init_params(self, rng: np.random.Generator, ph: PortHamiltonian, task: Task) -> Any:
        return {"log_kd": np.zeros(ph.m)}

    def control(self, t: Any, z: Any, params: Any, ph: PortHamiltonian, task: Task) -> Any:
        return -ph.xp.exp(params["log_kd"]) * ph.passive_output(z)

    def desired_energy(self, z: Any, params: Any, ph: PortHamiltonian, task: Task) -> Any:
        return ph.hamiltonian(z)

    def injected_damping(self, t: Any, z: Any, params: Any, ph: PortHamiltonian, task: Task) -> Any:
        xp = ph.xp
        return diagonal_matrices(xp, xp.exp(params["log_kd"]) * xp.ones_like(z[:, : ph.m]))


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [ThreeCarts]


@hookimpl
def phbench_controllers() -> list[type[Controller]]:
    return [DampingInjection]
