"""Two-link pendulum with parallel joint elasticity (the paper's 2-link torsional pendulum).

Coordinates q = (q1, q2): q1 the angle of link 1 from the downward vertical, q2 the angle of
link 2 relative to link 1 (rad); p = M(q) qdot; both joints actuated (g = I), viscous
friction d_i at each joint. With a = m1 lc1^2 + m2 (l1^2 + lc2^2) + I1 + I2,
b = m2 l1 lc2 and c = m2 lc2^2 + I2 (paper, Section 5):

    M(q) = [[a + 2 b cos q2, c + b cos q2],
            [c + b cos q2,   c           ]]
    V(q) = (m1 lc1 + m2 l1) g (1 - cos q1) + m2 lc2 g (1 - cos(q1 + q2))
           + 1/2 k1 (q1 - r1)^2 + 1/2 k2 (q2 - r2)^2

V is the paper's V_g + V_e plus the constant that makes V(0) = 0 (same dynamics).
Defaults: two uniform rods, m = 1 kg, l = 1 m, lc = 0.5 m, I = m l^2 / 12 about the centre
of mass, springs k = 0.5 N m/rad at rest angle 0, friction 0.01 N m s/rad per joint. The
springs make the dynamics non-periodic in q. Swing-up target: q* = (pi, 0), both links up.
"""

from __future__ import annotations

import math
from typing import Any

from phbench import Parameter, System, diagonal_matrix, hookimpl, standard_tasks


class TwoLinkPendulum(System):
    name = "two_link"
    n = 2
    m = 2
    angles = (True, True)
    periodic = (False, False)
    perturbation_roles = {
        "stiffness": ("stiffness1", "stiffness2"),
        "damping": ("friction1", "friction2"),
        "inertia": ("inertia1", "inertia2"),
        "potential": ("gravity",),
    }
    parameters = {
        "mass1": Parameter(1.0, "kg", "mass of link 1", low=0.8, high=1.2, admissible="positive"),
        "mass2": Parameter(1.0, "kg", "mass of link 2", low=0.8, high=1.2, admissible="positive"),
        "length1": Parameter(1.0, "m", "length of link 1", admissible="positive"),
        "length2": Parameter(
            1.0, "m", "length of link 2 (enters through com2 and inertia2)", admissible="positive"
        ),
        "com1": Parameter(
            0.5, "m", "centre of mass of link 1 from joint 1", admissible="nonnegative"
        ),
        "com2": Parameter(
            0.5, "m", "centre of mass of link 2 from joint 2", admissible="nonnegative"
        ),
        "inertia1": Parameter(
            1 / 12, "kg m^2", "inertia of link 1 about its centre of mass", admissible="positive"
        ),
        "inertia2": Parameter(
            1 / 12, "kg m^2", "inertia of link 2 about its centre of mass", admissible="positive"
        ),
        "stiffness1": Parameter(
            0.5, "N m/rad", "spring at joint 1", low=0.4, high=0.6, admissible="nonnegative"
        ),
        "stiffness2": Parameter(
            0.5, "N m/rad", "spring at joint 2", low=0.4, high=0.6, admissible="nonnegative"
        ),
        "rest1": Parameter(0.0, "rad", "rest angle of spring 1"),
        "rest2": Parameter(0.0, "rad", "rest angle of spring 2"),
        "friction1": Parameter(
            0.01, "N m s/rad", "viscous damping at joint 1", 0.008, 0.012, admissible="nonnegative"
        ),
        "friction2": Parameter(
            0.01, "N m s/rad", "viscous damping at joint 2", 0.008, 0.012, admissible="nonnegative"
        ),
        "gravity": Parameter(9.81, "m/s^2", "gravitational acceleration", admissible="nonnegative"),
    }
    tasks = standard_tasks((math.pi, 0.0))

    def _inertia_terms(self) -> tuple[float, float, float]:
        """(a, b, c) of M(q) = [[a + 2 b cos q2, c + b cos q2], [c + b cos q2, c]]."""
        c = self.mass2 * self.com2**2 + self.inertia2
        a = self.mass1 * self.com1**2 + self.mass2 * self.length1**2 + self.inertia1 + c
        b = self.mass2 * self.length1 * self.com2
        return a, b, c

    def mass_inv(self, xp: Any, q: Any) -> Any:
        a, b, c = self._inertia_terms()
        cos2 = xp.cos(q[:, 1])
        m11 = a + 2.0 * b * cos2
        m12 = c + b * cos2
        m22 = c * xp.ones_like(cos2)
        det = m11 * m22 - m12 * m12
        rows = [
            xp.stack([m22 / det, -m12 / det], axis=-1),
            xp.stack([-m12 / det, m11 / det], axis=-1),
        ]
        return xp.stack(rows, axis=-2)

    def potential(self, xp: Any, q: Any) -> Any:
        q1, q2 = q[:, 0], q[:, 1]
        gravity = self.gravity * (
            (self.mass1 * self.com1 + self.mass2 * self.length1) * (1.0 - xp.cos(q1))
            + self.mass2 * self.com2 * (1.0 - xp.cos(q1 + q2))
        )
        springs = 0.5 * self.stiffness1 * (q1 - self.rest1) ** 2
        springs = springs + 0.5 * self.stiffness2 * (q2 - self.rest2) ** 2
        return gravity + springs

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [1.0, 1.0])

    def damping(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [self.friction1, self.friction2])


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [TwoLinkPendulum]
