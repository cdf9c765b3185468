"""Planar pendulum: one rigid link, angle q from the downward vertical.

    H(q, p) = p^2 / (2 m l^2) + m g l (1 - cos q),   g(q) = b,   D = 0

q in rad (q = 0 hanging down), p = m l^2 qdot in kg m^2/s, u a torque scaled by the input
gain b. The paper draws m, l and b from U(0, 2) (``sample_parameters``); fixed runs use the
defaults. The dynamics are 2 pi-periodic in q.
"""

from __future__ import annotations

import math
from typing import Any

from phbench import Parameter, System, constant_matrix, hookimpl, standard_tasks


class PlanarPendulum(System):
    name = "planar"
    n = 1
    m = 1
    angles = (True,)
    periodic = (True,)
    perturbation_roles = {"potential": ("gravity",)}  # no spring, D = 0, m l^2 also scales V
    parameters = {
        "mass": Parameter(
            1.0, "kg", "point mass at the tip", low=0.0, high=2.0, admissible="positive"
        ),
        "length": Parameter(1.0, "m", "link length", low=0.0, high=2.0, admissible="positive"),
        "gain": Parameter(1.0, "-", "input gain b", low=0.0, high=2.0, admissible="positive"),
        "gravity": Parameter(9.81, "m/s^2", "gravitational acceleration", admissible="nonnegative"),
    }
    tasks = standard_tasks((math.pi,))

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0 / (self.mass * self.length**2)]])

    def potential(self, xp: Any, q: Any) -> Any:
        return self.mass * self.gravity * self.length * (1.0 - xp.cos(q[:, 0]))

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[self.gain]])

    def damping(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[0.0]])


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [PlanarPendulum]
