"""The Duffing oscillator as a phbench system plugin (an example third-party package).

A mass on a hardening spring with viscous damping, driven by a force u:

    H(x, p) = p^2 / (2 m) + 1/2 a x^2 + 1/4 b x^4,   g(x) = 1,   D = c

x in m (a position, not an angle), p = m xdot in kg m/s, u in N; a in N/m, b in N/m^3,
c in N s/m. With b = 0 it is the linear mass-spring-damper; b > 0 stiffens the spring
with amplitude. Tasks: regulate to rest at x* = 0, or hold the set point x* = 1 m, from
x0 ~ U(-2, 2) m and xdot0 ~ U(-2, 2) m/s.
"""

from __future__ import annotations

from typing import Any

from phbench import Parameter, System, Task, constant_matrix, hookimpl

BOX = (-2.0, 2.0)


class Duffing(System):
    name = "duffing"
    n = 1
    m = 1
    angles = (False,)
    periodic = (False,)
    parameters = {
        "mass": Parameter(1.0, "kg", "moving mass m", low=0.8, high=1.2, admissible="positive"),
        "linear": Parameter(1.0, "N/m", "linear stiffness a", low=0.5, high=1.5),
        "cubic": Parameter(
            0.5,
            "N/m^3",
            "cubic (hardening) stiffness b",
            low=0.0,
            high=1.0,
            admissible="nonnegative",
        ),
        "friction": Parameter(
            0.05, "N s/m", "viscous damping c", low=0.02, high=0.08, admissible="nonnegative"
        ),
    }
    tasks = {
        "regulation": Task(
            "regulation", (0.0,), BOX, BOX, "regulate to rest at x* = 0", cost="likelihood"
        ),
        "setpoint": Task("setpoint", (1.0,), BOX, BOX, "hold x* = 1 m at rest", cost="quadratic"),
    }

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0 / self.mass]])

    def potential(self, xp: Any, q: Any) -> Any:
        x = q[:, 0]
        return 0.5 * self.linear * x**2 + 0.25 * self.cubic * x**4

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0]])

    def damping(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[self.friction]])


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [Duffing]
