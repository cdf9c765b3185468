"""A fully actuated plant with three degrees of freedom, for tests of what n >= 3 changes
(importable as ``three_dof`` with tests/ on the path; it uses the public ``phbench`` API
only, as a third-party plugin would).

``ThreeDof`` (plugin name ``three_dof``): two revolute joints and one prismatic joint, each
with its own motor, q = (theta1 [rad], theta2 [rad], r [m]). The inertia is constant,
M = diag(J, J, m), torsional springs k hold the angles at 0 and a linear spring s holds r
at r0, with viscous damping c on the angles and b on r:

    H(q, p) = (p1^2 + p2^2) / (2 J) + p3^2 / (2 m) + k (theta1^2 + theta2^2) / 2
              + s (r - r0)^2 / 2,        g = I_3,        D = diag(c, c, b).

J and m have distributions (for scores over drawn plants); the springs break the angles'
periodicity, so no coordinate is periodic. Its one task ``reach`` brings the plant from
a box around the target to q* = (0.5, -0.5, 1.0) at rest.

``registered()`` adds the plugin to the process-wide registry for a block of code (an
in-process sweep, report or plot of it), and reloads the registry without it afterwards.
"""

from __future__ import annotations

import sys
from contextlib import AbstractContextManager
from typing import Any

import in_process_plugins

from phbench import Parameter, System, Task, diagonal_matrix, hookimpl

NAME = "three_dof"
#: the registration's (made-up) distribution and version, as ``phbench list`` shows them
DISTRIBUTION, VERSION = "three-dof-test-plant", "0"
SOFT = "nonnegative"  # a spring or a damper may be switched off


class ThreeDof(System):
    """Two revolute joints and a prismatic one, all actuated (see the module)."""

    name = NAME
    n = 3
    m = 3
    angles = (True, True, False)
    periodic = (False, False, False)
    parameters = {
        "inertia": Parameter(0.5, "kg m^2", "each revolute link's inertia J", 0.4, 0.6, "positive"),
        "mass": Parameter(1.0, "kg", "the sliding mass m", 0.8, 1.2, "positive"),
        "stiffness": Parameter(1.0, "N m/rad", "each torsional spring k", admissible=SOFT),
        "spring": Parameter(2.0, "N/m", "the linear spring s", admissible=SOFT),
        "rest": Parameter(1.0, "m", "the spring's rest length r0", admissible="positive"),
        "friction": Parameter(0.1, "N m s/rad", "each revolute joint's damping c", admissible=SOFT),
        "drag": Parameter(0.2, "N s/m", "the prismatic joint's damping b", admissible=SOFT),
    }
    tasks = {
        "reach": Task(
            "reach",
            (0.5, -0.5, 1.0),
            q_box=((-0.5, 1.0), (-1.0, 0.5), (0.8, 1.2)),
            qdot_box=(-0.5, 0.5),
            doc="reach theta = (0.5, -0.5) rad, r = 1 m at rest",
        )
    }

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [1.0 / self.inertia, 1.0 / self.inertia, 1.0 / self.mass])

    def potential(self, xp: Any, q: Any) -> Any:
        torsion = 0.5 * self.stiffness * (q[:, 0] ** 2 + q[:, 1] ** 2)
        return torsion + 0.5 * self.spring * (q[:, 2] - self.rest) ** 2

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [1.0, 1.0, 1.0])

    def damping(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [self.friction, self.friction, self.drag])


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [ThreeDof]


def registered() -> AbstractContextManager[None]:
    """``three_dof`` in ``phbench.default_registry()`` while the block runs; afterwards the
    registry is loaded afresh from the installed entry points (without it) on next use."""
    return in_process_plugins.registered(sys.modules[__name__], DISTRIBUTION, VERSION)
