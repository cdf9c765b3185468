"""Deliberately broken plugins, one realistic mistake each, for the contract kit's tests.

Every class is a correct plant or controller (the template's mass on a spring, output
feedback) but for the one defect its docstring names; ``EXPECTED`` says which check must
catch it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from phbench import (
    Controller,
    Parameter,
    System,
    Task,
    constant_matrix,
    diagonal_matrix,
    hookimpl,
)
from phbench.cli.templates import skeleton

BOX = (-2.0, 2.0)


def _template_plant() -> type[System]:
    """The plant ``phbench new-plugin`` writes (H = p^2 / (2 m) + 1/2 k q^2, g = 1, D = c),
    built from the template's module text: the correct plugin the broken ones start from."""
    namespace: dict[str, Any] = {}
    exec(skeleton("good_spring")["phbench_good_spring.py"], namespace)
    return namespace["GoodSpring"]


Spring = _template_plant()


class NegativeMass(Spring):
    """The mass distribution reaches below zero (a typo in the bounds): M^-1 < 0."""

    name = "negative_mass"
    parameters = {**Spring.parameters, "mass": Parameter(0.5, "kg", low=-2.0, high=1.0)}


class AsymmetricMass(Spring):
    """Two masses whose coupling was entered in one corner of M^-1 only."""

    name = "asymmetric_mass"
    n, m = 2, 2
    angles, periodic = (False, False), (False, False)
    tasks = {"regulation": Task("regulation", (0.0, 0.0), BOX, BOX)}

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0, 0.3], [0.0, 1.0]])

    def potential(self, xp: Any, q: Any) -> Any:
        return 0.5 * self.stiffness * (q[:, 0] ** 2 + q[:, 1] ** 2)

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [1.0, 1.0])

    def damping(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [self.friction, self.friction])


class NegativeFriction(Spring):
    """The friction distribution is centred on zero: D < 0 for some drawn plants."""

    name = "negative_friction"
    parameters = {**Spring.parameters, "friction": Parameter(0.0, "N s/m", low=-0.1, high=0.1)}


class KinkedSpring(Spring):
    """|q| written as sqrt(q^2): V is fine, its gradient is 0/0 = NaN at the target q = 0."""

    name = "kinked_spring"

    def potential(self, xp: Any, q: Any) -> Any:
        return self.stiffness * xp.sqrt(q[:, 0] ** 2)


class SteppedSpring(Spring):
    """A "wall" modelled as a jump of V by 5 J at q = 0.5: autodiff sees no force there, so
    trajectories cross it and H jumps (the gradient does not belong to this H)."""

    name = "stepped_spring"

    def potential(self, xp: Any, q: Any) -> Any:
        wall = xp.where(q[:, 0] > 0.5, 5.0 * xp.ones_like(q[:, 0]), xp.zeros_like(q[:, 0]))
        return 0.5 * self.stiffness * q[:, 0] ** 2 + wall


class PeriodicSpring(Spring):
    """A pendulum on a torsional spring declared 2 pi-periodic (the spring breaks it)."""

    name = "periodic_spring"
    angles, periodic = (True,), (True,)

    def potential(self, xp: Any, q: Any) -> Any:
        return 9.81 * (1.0 - xp.cos(q[:, 0])) + 0.5 * self.stiffness * q[:, 0] ** 2


class MisnamedRole(Spring):
    """A perturbation role that scales a parameter the spring does not have."""

    name = "misnamed_role"
    perturbation_roles = {"stiffness": ("spring_constant",)}


class BroadcastFriction(Spring):
    """Builds D by scaling a (1, 1) identity by the friction, which is right for one
    plant but multiplies a batch of plants' frictions into every configuration."""

    name = "broadcast_friction"

    def damping(self, xp: Any, q: Any) -> Any:
        return self.friction * xp.eye(1, dtype=q.dtype)[None] * xp.ones_like(q)[:, :, None]


class ShortTarget(AsymmetricMass):
    """Two coordinates, but the swing-up target lists one angle."""

    name = "short_target"
    tasks = {"swingup": Task("swingup", (math.pi,))}

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [1.0, 1.0])


class ThirdJoint(AsymmetricMass):
    """Two masses declared (n = 2), but the code still has the third of the three-mass chain
    it was copied from: M^-1 is 3 x 3 and V reads q[:, 2]."""

    name = "third_joint"

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [1.0 / self.mass] * 3)

    def potential(self, xp: Any, q: Any) -> Any:
        return 0.5 * self.stiffness * (q[:, 0] ** 2 + q[:, 1] ** 2 + q[:, 2] ** 2)


class ThirdCoordinate(ThirdJoint):
    """The same copy with M^-1 fixed to 2 x 2: V still reads q[:, 2], which is out of range."""

    name = "third_coordinate"

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [1.0 / self.mass] * 2)


class EnergyPump(Controller):
    """Claims passivity w.r.t. H_d = H but feeds the passive output back with the wrong
    sign, u = +k y: dH/dt = k |y|^2 - d > 0."""

    name = "energy_pump"
    passive = True

    def init_params(self, rng: np.random.Generator, ph: Any, task: Task) -> Any:
        return {"log_gain": np.zeros(ph.m)}

    def control(self, t: Any, z: Any, params: Any, ph: Any, task: Task) -> Any:
        return ph.xp.exp(params["log_gain"]) * ph.passive_output(z)

    def desired_energy(self, z: Any, params: Any, ph: Any, task: Task) -> Any:
        return ph.hamiltonian(z)


class FlatOutput(EnergyPump):
    """Returns u of shape (B,) instead of (B, m)."""

    name = "flat_output"
    passive = False

    def control(self, t: Any, z: Any, params: Any, ph: Any, task: Task) -> Any:
        return -ph.passive_output(z)[:, 0]


class Dither(EnergyPump):
    """Adds noise from numpy's global generator: u is not a function of (t, z)."""

    name = "dither"
    passive = False

    def control(self, t: Any, z: Any, params: Any, ph: Any, task: Task) -> Any:
        noise = ph.backend.asarray(np.random.standard_normal((z.shape[0], ph.m)))
        return -ph.passive_output(z) + 0.01 * noise


#: plugin name -> (the check that must fail, a phrase its message must contain)
EXPECTED = {
    "negative_mass": ("mass_inverse_spd", "not positive definite at q = ("),
    "asymmetric_mass": ("mass_inverse_spd", "not symmetric at q = ("),
    "negative_friction": ("damping_psd", "not positive semidefinite at q = ("),
    "kinked_spring": ("finite_gradient", "grad H is not finite at q = (0), p = (0)"),
    "stepped_spring": ("energy_conservation", "energy is not conserved"),
    "periodic_spring": ("periodicity", "q1 is declared periodic, but potential changes"),
    "misnamed_role": (
        "declaration",
        "perturbation role 'stiffness' names unknown parameters ['spring_constant']",
    ),
    "broadcast_friction": ("plant_batch", "a batch of plants: damping returned shape"),
    "short_target": ("tasks", "task 'swingup': target q* = (3.141592653589793,) has 1 entries"),
    "energy_pump": ("closed_loop", "the closed loop is not passive: dH_d/dt ="),
    "third_joint": (
        "declaration",
        "system 'third_joint' declares n = 2, m = 2, but mass_inv returned shape (7, 3, 3) "
        "for q of shape (7, 2), expected (7, 2, 2) = (B, n, n)",
    ),
    "third_coordinate": (
        "declaration",
        "system 'third_coordinate' declares n = 2, m = 2, but potential, given q of shape "
        "(7, 2) = (B, n), raised IndexError: index 2 is out of bounds for dimension 1 with "
        "size 2 (raised at ",
    ),
    "flat_output": (
        "controller_shapes",
        "controller 'flat_output' returned u of shape (50,) for a batch of 50 states; "
        "expected (50, 1) = (B, m)",
    ),
    "dither": ("controller_determinism", "u(t, z) changes between two calls"),
}


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [
        Spring,
        NegativeMass,
        AsymmetricMass,
        NegativeFriction,
        KinkedSpring,
        SteppedSpring,
        PeriodicSpring,
        MisnamedRole,
        BroadcastFriction,
        ShortTarget,
        ThirdJoint,
        ThirdCoordinate,
    ]


@hookimpl
def phbench_controllers() -> list[type[Controller]]:
    return [EnergyPump, FlatOutput, Dither]
