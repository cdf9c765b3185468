"""Torsional pendulum: a pendulum on a torsional spring, with viscous joint damping.

    H(q, p) = p^2 / (2 J) + m g r (1 - cos q) + 1/2 k q^2,   g(q) = 1,   D = d

q in rad from the downward vertical, p = J qdot in kg m^2/s, u a torque in N m. Defaults
J = 1, m = 1, r = 1, k = 0.5, d = 0.01, g = 9.81 (the optimal energy-shaping literature's
plant). The spring makes the dynamics non-periodic in q: q = pi and q = -pi are different
states, so the swing-up target is q* = +pi and angles are never wrapped.
Distributions (for robustness studies): +-20 % around each default but gravity.
"""

from __future__ import annotations

import math
from typing import Any

from phbench import Parameter, System, constant_matrix, hookimpl, standard_tasks


class TorsionalPendulum(System):
    name = "torsional"
    n = 1
    m = 1
    angles = (True,)
    periodic = (False,)
    perturbation_roles = {
        "stiffness": ("stiffness",),
        "damping": ("friction",),
        "inertia": ("inertia",),
        "potential": ("gravity",),
    }
    parameters = {
        "inertia": Parameter(
            1.0, "kg m^2", "moment of inertia J", low=0.8, high=1.2, admissible="positive"
        ),
        "mass": Parameter(1.0, "kg", "mass m", low=0.8, high=1.2, admissible="positive"),
        "radius": Parameter(
            1.0, "m", "distance of the mass from the axis r", 0.8, 1.2, admissible="nonnegative"
        ),
        "stiffness": Parameter(
            0.5, "N m/rad", "spring stiffness k", low=0.4, high=0.6, admissible="nonnegative"
        ),
        "friction": Parameter(
            0.01, "N m s/rad", "viscous damping d", low=0.008, high=0.012, admissible="nonnegative"
        ),
        "gravity": Parameter(9.81, "m/s^2", "gravitational acceleration", admissible="nonnegative"),
    }
    tasks = standard_tasks((math.pi,))

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0 / self.inertia]])

    def potential(self, xp: Any, q: Any) -> Any:
        angle = q[:, 0]
        gravity = self.mass * self.gravity * self.radius * (1.0 - xp.cos(angle))
        return gravity + 0.5 * self.stiffness * angle**2

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0]])

    def damping(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[self.friction]])


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [TorsionalPendulum]
