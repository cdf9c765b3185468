"""``neural_ph``: a structured neural port-Hamiltonian model, learned M^-1, V, g and D.

The model (structure ``port_hamiltonian``) is an object with ``n``, ``m`` and the four pH
functions of q (the interface of ``phbench.System``), so
``phbench.PortHamiltonian(model, backend)`` derives H, grad H and the vector field
f_theta(z, u) = F_theta grad H_theta + G_theta u exactly as for a plant (paper eq. f-theta).
Each component is structured by construction:

- M^-1(q) (1/(kg m^2) for rotary joints), by ``mass_factor``: ``"cholesky"`` (the
  default), L(q) L(q)^T + eps I with L(q) (n, n) lower triangular from an MLP with
  n (n + 1) / 2 linear outputs r(q): the first n give the diagonal L_ii = softplus(r_i) > 0,
  the others the strict lower part row by row, L_ij = r_{n + i (i - 1) / 2 + j} for j < i
  (0-based); ``"square"`` (the model of files written before the setting existed),
  L(q)^T L(q) + eps I with L(q) the (n, n) reshaped output of an MLP with n^2 outputs.
  Either is symmetric and positive definite (every eigenvalue >= eps) for any parameters.
  They differ at initialisation: a random square factor is singular somewhere for every
  seed (det L changes sign across the task box: on the two-link plant the smallest
  eigenvalue of M^-1 over its box is eps = 1e-3 for seeds 0-2, against >= 0.34 for the
  plant), and the gradient of a direction of L is proportional to its size, so a collapsed
  direction hardly recovers. The Cholesky factor starts at M^-1 = (c + eps) I for every q,
  c = ``initial_mass_inv`` (last layer zero but the diagonal outputs' bias,
  softplus^-1(sqrt c)): a fixed scale, not one read off the plant, since a learned model
  takes only n, m, the coordinate flags and V_true(0) from the true system (outside the
  ``known`` ablations), and ``init_params`` does not see the data; c = 1 is the M^-1 of the
  built-in one-joint plants at their default parameters and inside the range of the
  two-link plant's eigenvalues (0.34 to 15.1);
- V(q) = V_theta(q) - V_theta(0) + V_true(0) + 1/2 q_s^T S q_s: an MLP anchored at q = 0 to
  the known value of the true potential (this removes the additive offset that the dynamics
  cannot see), plus, with ``spring`` on (the default), a learned joint spring: q_s the
  non-periodic coordinates, S = diag(softplus(gain s)) positive definite for any parameters.
  This is a structural prior (elastic joints with rest angle 0, the torsional and two-link
  plants): a bounded tanh network cannot continue a quadratic potential beyond the states
  it was trained on, while the quadratic term does, so rollouts that leave the training
  box (a spring-loaded pendulum started at |q| = 2 pi swings out to |q| ~ 8.5 rad) keep the
  right restoring torque. Periodic coordinates get no spring term;
- g(q): the (n, m) reshaped output of an MLP;
- D(q), by ``damping``: ``"constant"``, diag(softplus(gain d)), a learned vector d (n,);
  ``"state"``, L_D(q)^T L_D(q) with L_D the (n, n) reshaped output of an MLP; ``"none"``,
  D = 0. Each is symmetric positive semidefinite for any parameters.

Network inputs (features of q, shape (B, k)): a periodic coordinate (``system.periodic``)
enters as (cos q_i, sin q_i) only, which makes the model exactly 2 pi-periodic in it. A
non-periodic angle (``system.angles``; periodic rigid-body dynamics plus a joint spring)
enters, with ``angle_features`` on (the default), as (cos q_i, sin q_i), preceded by
q_i / ``coordinate_scale`` only when ``raw_angles`` is on (default off) or ``spring`` is
off (then only q_i can carry the non-periodic part). With the default,
M^-1, g, D and the network part of V are 2 pi-periodic in every angle, as the rigid-body
terms (inertia, input geometry, gravity) of a linkage are, and the only non-periodic part of
the model is the learned spring: the model then has the true plants' structure outside the
states it was trained on, where a network of q_i would extrapolate arbitrarily. Any other
non-periodic coordinate (or an angle with ``angle_features`` off) enters as
q_i / ``coordinate_scale`` (default pi, so the +-2 pi task box maps to +-2 and tanh units
are not saturated at initialisation).

Default sizes are the paper's (Section 5, NN architectures): M^-1 300-300-300 tanh, g
400-400 tanh, V 50-50 tanh. Components named in ``known`` are not learned: the model calls
the true system's function instead (for ablations with partly known structure).

Parameters are a nested dict of arrays (numpy at initialisation, the same numbers on every
backend for a seed; backend arrays once converted by ``Backend.parameters``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from phbench import (
    ACTIVATIONS,
    LearnedModel,
    PhbenchError,
    System,
    activation,
    check_widths,
    diagonal_matrix,
    hookimpl,
    mlp_apply,
    mlp_init,
)

Array = Any
COMPONENTS: tuple[str, ...] = ("mass_inv", "potential", "input_matrix", "damping")
DAMPING_KINDS: tuple[str, ...] = ("constant", "state", "none")
MASS_FACTORS: tuple[str, ...] = ("cholesky", "square")
#: The settings of a model file written before the spring prior (``file_settings``).
LEGACY_SETTINGS = {"spring": False, "raw_angles": True, "coordinate_scale": 1.0, "scalar_gain": 1.0}
#: The M^-1 factor of a model file written before ``mass_factor`` (``file_settings``).
LEGACY_MASS_FACTOR = {"mass_factor": "square"}
#: The parameter key of the M^-1 network by ``mass_factor``: a parameter tree names its
#: factor, so a stored tree (a run's parameters, a model file) rebuilds the model that made
#: it whatever today's default (``tree_settings``).
MASS_KEYS = {"cholesky": "mass_cholesky", "square": "mass_inv"}


@dataclass(frozen=True)
class NeuralPHSettings:
    """Architecture of a ``NeuralPH``.

    Attributes:
        mass_hidden, potential_hidden, input_hidden, damping_hidden: hidden layer widths
            of the M^-1 (L factor), V, g and state-dependent D (L_D factor) networks.
        activation: hidden activation of every network (output layers are linear).
        mass_factor: ``cholesky`` (L L^T, L lower triangular with a softplus diagonal) or
            ``square`` (L^T L, L a full (n, n) output; the model of files written before
            this setting): see the module docstring.
        initial_mass_inv: c, the Cholesky model's M^-1 = (c + eps) I at initialisation
            (1/(kg m^2) for rotary joints); unused by ``square``.
        damping: ``constant`` (softplus diagonal), ``state`` (L_D^T L_D) or ``none``.
        initial_damping: the diagonal of D at initialisation for ``constant`` (N m s/rad).
        eps: the floor eps of M^-1 = L L^T + eps I.
        angle_features: (cos q_i, sin q_i) as features of non-periodic angle coordinates.
        raw_angles: q_i / coordinate_scale as a feature of non-periodic angle coordinates
            too (only with ``angle_features``; without it the angle itself is the feature;
            implied when ``spring`` is off).
        coordinate_scale: a non-periodic q_i enters the networks as q_i / coordinate_scale.
        spring: add the learned joint spring 1/2 sum_i softplus(s_i) q_i^2 over the
            non-periodic coordinates to V (no effect on a plant without any).
        initial_stiffness: the stiffness at initialisation (N m/rad).
        scalar_gain: the constant damping diagonal and the spring stiffnesses are
            softplus(scalar_gain * raw) of their raw parameters: Adam moves every parameter
            by about lr per step whatever its gradient, so without a gain these few scalars,
            on which the whole fit depends (a wrong stiffness leaves a residual that a
            periodic network cannot absorb), need thousands of steps to move by 1.
        known: components taken from the true system instead of learned (names from
            ``mass_inv``, ``potential``, ``input_matrix``, ``damping``).
    """

    mass_hidden: tuple[int, ...] = (300, 300, 300)
    potential_hidden: tuple[int, ...] = (50, 50)
    input_hidden: tuple[int, ...] = (400, 400)
    damping_hidden: tuple[int, ...] = (50, 50)
    activation: str = "tanh"
    mass_factor: str = "cholesky"
    initial_mass_inv: float = 1.0
    damping: str = "constant"
    initial_damping: float = 0.05
    eps: float = 1e-3
    angle_features: bool = True
    raw_angles: bool = False
    coordinate_scale: float = math.pi
    spring: bool = True
    initial_stiffness: float = 0.1
    scalar_gain: float = 10.0
    known: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise PhbenchError(
                f"activation must be one of {', '.join(ACTIVATIONS)}, got {self.activation!r}"
            )
        if self.mass_factor not in MASS_FACTORS:
            raise PhbenchError(
                f"mass_factor must be one of {', '.join(MASS_FACTORS)}, got {self.mass_factor!r}"
            )
        if self.damping not in DAMPING_KINDS:
            raise PhbenchError(
                f"damping must be one of {', '.join(DAMPING_KINDS)}, got {self.damping!r}"
            )
        unknown = [name for name in self.known if name not in COMPONENTS]
        if unknown:
            raise PhbenchError(
                f"unknown known component {unknown[0]!r} (known: {', '.join(COMPONENTS)})"
            )
        for name in ("mass_hidden", "potential_hidden", "input_hidden", "damping_hidden"):
            check_widths(name, getattr(self, name))
        if not self.eps > 0:
            raise PhbenchError(f"eps must be positive, got {self.eps!r}")
        if not self.initial_mass_inv > 0:
            raise PhbenchError(f"initial_mass_inv must be positive, got {self.initial_mass_inv!r}")
        if not self.initial_damping > 0:
            raise PhbenchError(f"initial_damping must be positive, got {self.initial_damping!r}")
        if not self.scalar_gain > 0:
            raise PhbenchError(f"scalar_gain must be positive, got {self.scalar_gain!r}")
        if not self.coordinate_scale > 0:
            raise PhbenchError(f"coordinate_scale must be positive, got {self.coordinate_scale!r}")
        if not self.initial_stiffness > 0:
            raise PhbenchError(
                f"initial_stiffness must be positive, got {self.initial_stiffness!r}"
            )

    def learned(self) -> tuple[str, ...]:
        """The components with parameters (D = 0 has none)."""
        skip = set(self.known) | ({"damping"} if self.damping == "none" else set())
        return tuple(name for name in COMPONENTS if name not in skip)


def feature_count(system: System, settings: NeuralPHSettings) -> int:
    """Width k of the network input phi(q) (see the module docstring)."""
    return sum(
        {"raw": 1, "trig": 2}[kind]
        for periodic, angle in zip(system.periodic, system.angles, strict=True)
        for kind in _feature_kinds(periodic, angle, settings)
    )


def _feature_kinds(periodic: bool, angle: bool, settings: NeuralPHSettings) -> tuple[str, ...]:
    """The features of one coordinate: ``raw`` (q_i / scale) and/or ``trig`` (cos, sin)."""
    if periodic:
        return ("trig",)
    if angle and settings.angle_features:
        # without the spring, only a feature of q_i itself can carry the non-periodicity
        return ("raw", "trig") if settings.raw_angles or not settings.spring else ("trig",)
    return ("raw",)


def init_params(system: System, settings: NeuralPHSettings, seed: int) -> dict[str, Any]:
    """Numpy parameters of every learned component, drawn with PCG64 from ``seed``.

    Keys (only for learned components): ``mass_cholesky`` (``cholesky``: n (n + 1) / 2
    outputs, the last layer zero but for the diagonal outputs' bias, see ``cholesky_init``)
    or ``mass_inv`` (``square``: n^2 outputs), ``potential``, ``input_matrix``: MLP layer
    lists; ``damping``: an MLP layer list (``state``) or {"raw": (n,)} with
    softplus(scalar_gain raw) = initial_damping (``constant``); ``spring`` (with V learned,
    ``spring`` on and a non-periodic coordinate): {"raw": (n_s,)} with softplus(scalar_gain
    raw) = initial_stiffness.
    """
    rng = np.random.default_rng(seed)
    n, m = system.n, system.m
    k = feature_count(system, settings)
    cholesky = settings.mass_factor == "cholesky"
    shapes = {
        "mass_inv": (k, *settings.mass_hidden, n * (n + 1) // 2 if cholesky else n * n),
        "potential": (k, *settings.potential_hidden, 1),
        "input_matrix": (k, *settings.input_hidden, n * m),
        "damping": (k, *settings.damping_hidden, n * n),
    }
    params: dict[str, Any] = {}
    for name in settings.learned():
        if name == "damping" and settings.damping == "constant":
            raw = np.log(np.expm1(settings.initial_damping)) / settings.scalar_gain
            params[name] = {"raw": np.full(n, raw)}
        elif name == "mass_inv" and cholesky:
            params[MASS_KEYS["cholesky"]] = cholesky_init(
                rng, shapes[name], n, settings.initial_mass_inv
            )
        else:
            params[name] = mlp_init(rng, shapes[name])
    springs = spring_count(system, settings)
    if springs:
        raw = np.log(np.expm1(settings.initial_stiffness)) / settings.scalar_gain
        params["spring"] = {"raw": np.full(springs, raw)}
    return params


def tree_settings(settings: NeuralPHSettings, params: dict[str, Any]) -> NeuralPHSettings:
    """``settings`` with the ``mass_factor`` that the parameter tree names (``MASS_KEYS``):
    the runs and files made before the Cholesky factor hold ``mass_inv``, the square one."""
    for factor, key in MASS_KEYS.items():
        if key in params and settings.mass_factor != factor:
            return replace(settings, mass_factor=factor)
    return settings


def cholesky_init(
    rng: np.random.Generator, sizes: tuple[int, ...], n: int, mass_inv: float
) -> list[dict[str, np.ndarray]]:
    """MLP layers of the Cholesky factor's network (``sizes``: features first, n (n + 1) / 2
    outputs last) with L(q) = sqrt(mass_inv) I for every q: the hidden layers drawn as by
    ``mlp_init``, the last layer's weights and bias zero except the bias of the n diagonal
    outputs, softplus^-1(sqrt(mass_inv)), so M^-1 = L L^T + eps I = (mass_inv + eps) I.

    The last layer's gradient (the hidden units' values) is nonzero, so the fit moves L off
    the constant from the first step.
    """
    layers = mlp_init(rng, sizes, zero_last=True)
    layers[-1]["b"][:n] = np.log(np.expm1(np.sqrt(mass_inv)))
    return layers


def spring_count(system: System, settings: NeuralPHSettings) -> int:
    """Number of learned spring stiffnesses: the non-periodic coordinates, if V is learned
    and ``spring`` is on."""
    if not settings.spring or "potential" not in settings.learned():
        return 0
    return sum(not periodic for periodic in system.periodic)


class NeuralPH(LearnedModel):
    """A learned pH model with the interface of ``phbench.System``.

    Arguments:
        system: the true system: supplies n, m, ``periodic``, ``angles``, V_true(0) for the
            anchor and the functions of the ``known`` components.
        settings: the architecture.
        params: the parameter tree (numpy or backend arrays) from ``init_params``.
    """

    name = "neural_ph"
    structure = "port_hamiltonian"
    Settings = NeuralPHSettings

    def __init__(self, system: System, settings: NeuralPHSettings, params: dict[str, Any]) -> None:
        settings = tree_settings(settings, params)
        mass_key = MASS_KEYS[settings.mass_factor]
        required = [mass_key if name == "mass_inv" else name for name in settings.learned()]
        required += ["spring"] if spring_count(system, settings) else []
        missing = [name for name in required if name not in params]
        if missing:
            raise PhbenchError(f"parameters lack the component {missing[0]!r}")
        super().__init__(system, settings, params)
        self._activations = {
            name: [settings.activation] * len(widths) + ["linear"]
            for name, widths in (
                ("mass_inv", settings.mass_hidden),
                ("mass_cholesky", settings.mass_hidden),
                ("potential", settings.potential_hidden),
                ("input_matrix", settings.input_hidden),
                ("damping", settings.damping_hidden),
            )
        }

    def __repr__(self) -> str:
        return f"NeuralPH({self.system.name}, damping={self.settings.damping!r})"

    @classmethod
    def hidden_settings(cls, widths: tuple[int, ...]) -> dict[str, Any]:
        """``hidden`` sets the M^-1, V and g networks (D keeps its own widths)."""
        return {"mass_hidden": widths, "potential_hidden": widths, "input_hidden": widths}

    @classmethod
    def file_settings(cls, raw: dict[str, Any]) -> NeuralPHSettings:
        """The settings of a model file, completed for the files of earlier models: one
        written before the spring prior existed (its settings lack ``spring``) holds the
        model of that time: no spring, raw angle features, q unscaled, scalar gain 1; one
        written before ``mass_factor`` (every file without the key) the square factor
        M^-1 = L^T L + eps I."""
        settings = raw if "spring" in raw else raw | LEGACY_SETTINGS
        return cls.make_settings(**(LEGACY_MASS_FACTOR | settings))

    @classmethod
    def init_params(cls, system: System, settings: NeuralPHSettings, seed: int) -> dict[str, Any]:
        """``init_params`` of this module."""
        return init_params(system, settings, seed)

    def with_settings(self, **changes: Any) -> NeuralPH:
        """The same parameters under changed settings (e.g. ``damping='none'``)."""
        return NeuralPH(self.system, replace(self.settings, **changes), self.params)

    # -- features -----------------------------------------------------------------------
    def features(self, xp: Any, q: Array) -> Array:
        """phi(q): (B, n) -> (B, k), see the module docstring."""
        columns = []
        for i, (periodic, angle) in enumerate(zip(self.periodic, self.angles, strict=True)):
            qi = q[:, i : i + 1]
            kinds = _feature_kinds(periodic, angle, self.settings)
            if "raw" in kinds:
                columns.append(qi / self.settings.coordinate_scale)
            if "trig" in kinds:
                columns += [xp.cos(qi), xp.sin(qi)]
        return xp.concat(columns, axis=-1)

    def _net(self, xp: Any, name: str, q: Array) -> Array:
        return mlp_apply(xp, self.params[name], self.features(xp, q), self._activations[name])

    def _square_factor(self, xp: Any, name: str, q: Array) -> Array:
        """L(q)^T L(q) with L the (n, n) reshaped network output: (B, n, n)."""
        factor = xp.reshape(self._net(xp, name, q), (q.shape[0], self.n, self.n))
        return xp.matrix_transpose(factor) @ factor

    def cholesky_factor(self, xp: Any, q: Array) -> Array:
        """L(q) (B, n) -> (B, n, n), lower triangular with L_ii = softplus(r_i) > 0 and
        L_ij = r_{n + i (i - 1) / 2 + j} (j < i) of the network output r (B, n (n + 1) / 2)
        (``mass_factor = "cholesky"``). In floating point softplus underflows to 0 far
        below r_i = 0 (``phbench.softplus``); the eps I of M^-1 keeps it definite there."""
        n = self.n
        raw = self._net(xp, MASS_KEYS["cholesky"], q)
        diagonal = activation(xp, "softplus", raw[:, :n])
        zero = xp.zeros_like(raw[:, 0])
        rows = [
            xp.stack(
                [raw[:, n + i * (i - 1) // 2 + j] for j in range(i)]
                + [diagonal[:, i]]
                + [zero] * (n - 1 - i),
                axis=-1,
            )
            for i in range(n)
        ]
        return xp.stack(rows, axis=-2)

    # -- the four pH functions ----------------------------------------------------------
    def mass_inv(self, xp: Any, q: Array) -> Array:
        """M^-1(q) = L L^T + eps I (``cholesky``) or L^T L + eps I (``square``): (B, n) ->
        (B, n, n), symmetric positive definite with eigenvalues >= eps."""
        if "mass_inv" in self.settings.known:
            return self.system.mass_inv(xp, q)
        eye = diagonal_matrix(xp, q, [1.0] * self.n)
        if self.settings.mass_factor == "square":
            return self._square_factor(xp, "mass_inv", q) + self.settings.eps * eye
        factor = self.cholesky_factor(xp, q)
        return factor @ xp.matrix_transpose(factor) + self.settings.eps * eye

    def potential(self, xp: Any, q: Array) -> Array:
        """V(q) = V_theta(q) - V_theta(0) + V_true(0) + spring in J: (B, n) -> (B,)."""
        if "potential" in self.settings.known:
            return self.system.potential(xp, q)
        raw = self._net(xp, "potential", q)[:, 0]
        zero = self._net(xp, "potential", xp.zeros_like(q[:1]))[0, 0]
        value = raw - zero + self.potential_at_zero
        if "spring" in self.params:
            raw_stiffness = self.settings.scalar_gain * self.params["spring"]["raw"]
            stiffness = activation(xp, "softplus", raw_stiffness)
            columns = [i for i, periodic in enumerate(self.periodic) if not periodic]
            for j, i in enumerate(columns):
                value = value + 0.5 * stiffness[j] * q[:, i] ** 2
        return value

    def stiffness(self) -> np.ndarray:
        """The learned spring stiffnesses softplus(gain s) (n_s,), empty without a spring."""
        if "spring" not in self.params:
            return np.zeros(0)
        raw = np.asarray(self.params["spring"]["raw"], dtype=float)
        return np.logaddexp(self.settings.scalar_gain * raw, 0.0)

    def input_matrix(self, xp: Any, q: Array) -> Array:
        """g(q): (B, n) -> (B, n, m)."""
        if "input_matrix" in self.settings.known:
            return self.system.input_matrix(xp, q)
        return xp.reshape(self._net(xp, "input_matrix", q), (q.shape[0], self.n, self.m))

    def damping(self, xp: Any, q: Array) -> Array:
        """D(q): (B, n) -> (B, n, n), symmetric PSD (``settings.damping`` picks the form)."""
        if "damping" in self.settings.known:
            return self.system.damping(xp, q)
        eye = diagonal_matrix(xp, q, [1.0] * self.n)
        if self.settings.damping == "none":
            return 0.0 * eye
        if self.settings.damping == "state":
            return self._square_factor(xp, "damping", q)
        raw = self.settings.scalar_gain * self.params["damping"]["raw"]
        diagonal = activation(xp, "softplus", raw)
        return eye * diagonal[None, None, :]


@hookimpl
def phbench_models() -> list[type[LearnedModel]]:
    return [NeuralPH]
