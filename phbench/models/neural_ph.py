"""A structured neural port-Hamiltonian model: learned M^-1(q), V(q), g(q) and D(q).

The model is an object with ``n``, ``m`` and the four pH functions of q (the interface of
``phbench.System``), so ``phbench.PortHamiltonian(model, backend)`` derives H, grad H and
the vector field f_theta(z, u) = F_theta grad H_theta + G_theta u exactly as for a plant
(paper eq. f-theta). Each component is structured by construction:

- M^-1(q) = L(q)^T L(q) + eps I, L(q) the (n, n) reshaped output of an MLP: symmetric and
  positive definite (every eigenvalue >= eps) for any parameters;
- V(q) = V_theta(q) - V_theta(0) + V_true(0): an MLP anchored at q = 0 to the known value
  of the true potential (this removes the additive offset that the dynamics cannot see);
- g(q): the (n, m) reshaped output of an MLP;
- D(q), by ``damping``: ``"constant"``, diag(softplus(d)) with a learned vector d (n,);
  ``"state"``, L_D(q)^T L_D(q) with L_D the (n, n) reshaped output of an MLP; ``"none"``,
  D = 0. Each is symmetric positive semidefinite for any parameters.

Network inputs (features of q, shape (B, k)): a periodic coordinate (``system.periodic``)
enters as (cos q_i, sin q_i) only, which makes the model exactly 2 pi-periodic in it; a
non-periodic coordinate enters as q_i itself, followed by (cos q_i, sin q_i) when it is an
angle (``system.angles``) and ``angle_features`` is on (the default: gravity terms are then
linear in the features while a spring term stays a function of q_i).

Default sizes are the paper's (Section 5, NN architectures): M^-1 300-300-300 tanh, g
400-400 tanh, V 50-50 tanh. Components named in ``known`` are not learned: the model calls
the true system's function instead (for ablations with partly known structure).

Parameters are a nested dict of arrays (numpy at initialisation, the same numbers on every
backend for a seed; backend arrays once converted by ``Backend.parameters``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from phbench.errors import PhbenchError
from phbench.nn import ACTIVATIONS, activation, mlp_apply, mlp_init
from phbench.system import System, diagonal_matrix

Array = Any
COMPONENTS: tuple[str, ...] = ("mass_inv", "potential", "input_matrix", "damping")
DAMPING_KINDS: tuple[str, ...] = ("constant", "state", "none")


@dataclass(frozen=True)
class NeuralPHSettings:
    """Architecture of a ``NeuralPH``.

    Attributes:
        mass_hidden, potential_hidden, input_hidden, damping_hidden: hidden layer widths
            of the M^-1 (L factor), V, g and state-dependent D (L_D factor) networks.
        activation: hidden activation of every network (output layers are linear).
        damping: ``constant`` (softplus diagonal), ``state`` (L_D^T L_D) or ``none``.
        initial_damping: the diagonal of D at initialisation for ``constant`` (N m s/rad).
        eps: the floor eps of M^-1 = L^T L + eps I.
        angle_features: add (cos q_i, sin q_i) for non-periodic angle coordinates.
        known: components taken from the true system instead of learned (names from
            ``mass_inv``, ``potential``, ``input_matrix``, ``damping``).
    """

    mass_hidden: tuple[int, ...] = (300, 300, 300)
    potential_hidden: tuple[int, ...] = (50, 50)
    input_hidden: tuple[int, ...] = (400, 400)
    damping_hidden: tuple[int, ...] = (50, 50)
    activation: str = "tanh"
    damping: str = "constant"
    initial_damping: float = 0.05
    eps: float = 1e-3
    angle_features: bool = True
    known: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise PhbenchError(
                f"activation must be one of {', '.join(ACTIVATIONS)}, got {self.activation!r}"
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
            widths = getattr(self, name)
            if not widths or any(int(w) < 1 for w in widths):
                raise PhbenchError(f"{name} must be positive widths, got {widths!r}")
        if not self.eps > 0:
            raise PhbenchError(f"eps must be positive, got {self.eps!r}")
        if not self.initial_damping > 0:
            raise PhbenchError(f"initial_damping must be positive, got {self.initial_damping!r}")

    def learned(self) -> tuple[str, ...]:
        """The components with parameters (D = 0 has none)."""
        skip = set(self.known) | ({"damping"} if self.damping == "none" else set())
        return tuple(name for name in COMPONENTS if name not in skip)


def feature_count(system: System, angle_features: bool) -> int:
    """Width k of the network input phi(q) (see the module docstring)."""
    count = 0
    for periodic, angle in zip(system.periodic, system.angles, strict=True):
        count += 2 if periodic else (3 if angle and angle_features else 1)
    return count


def init_params(system: System, settings: NeuralPHSettings, seed: int) -> dict[str, Any]:
    """Numpy parameters of every learned component, drawn with PCG64 from ``seed``.

    Keys (only for learned components): ``mass_inv``, ``potential``, ``input_matrix``: MLP
    layer lists; ``damping``: an MLP layer list (``state``) or {"raw": (n,)} with
    softplus(raw) = initial_damping (``constant``).
    """
    rng = np.random.default_rng(seed)
    n, m = system.n, system.m
    k = feature_count(system, settings.angle_features)
    shapes = {
        "mass_inv": (k, *settings.mass_hidden, n * n),
        "potential": (k, *settings.potential_hidden, 1),
        "input_matrix": (k, *settings.input_hidden, n * m),
        "damping": (k, *settings.damping_hidden, n * n),
    }
    params: dict[str, Any] = {}
    for name in settings.learned():
        if name == "damping" and settings.damping == "constant":
            raw = np.log(np.expm1(settings.initial_damping))
            params[name] = {"raw": np.full(n, raw)}
        else:
            params[name] = mlp_init(rng, shapes[name])
    return params


class NeuralPH:
    """A learned pH model with the interface of ``phbench.System``.

    Arguments:
        system: the true system: supplies n, m, ``periodic``, ``angles``, V_true(0) for the
            anchor and the functions of the ``known`` components.
        settings: the architecture.
        params: the parameter tree (numpy or backend arrays) from ``init_params``.
    """

    def __init__(self, system: System, settings: NeuralPHSettings, params: dict[str, Any]) -> None:
        missing = [name for name in settings.learned() if name not in params]
        if missing:
            raise PhbenchError(f"parameters lack the component {missing[0]!r}")
        self.system = system
        self.settings = settings
        self.params = params
        self.name = f"neural-{system.name}"
        self.n = system.n
        self.m = system.m
        self.periodic = system.periodic
        self.angles = system.angles
        self.potential_at_zero = float(system.potential(np, np.zeros((1, system.n)))[0])
        self._activations = {
            name: [settings.activation] * len(widths) + ["linear"]
            for name, widths in (
                ("mass_inv", settings.mass_hidden),
                ("potential", settings.potential_hidden),
                ("input_matrix", settings.input_hidden),
                ("damping", settings.damping_hidden),
            )
        }

    def __repr__(self) -> str:
        return f"NeuralPH({self.system.name}, damping={self.settings.damping!r})"

    def with_params(self, params: dict[str, Any]) -> NeuralPH:
        """The same model with other parameters (e.g. the traced ones inside a loss)."""
        return NeuralPH(self.system, self.settings, params)

    def with_settings(self, **changes: Any) -> NeuralPH:
        """The same parameters under changed settings (e.g. ``damping='none'``)."""
        return NeuralPH(self.system, replace(self.settings, **changes), self.params)

    # -- features -----------------------------------------------------------------------
    def features(self, xp: Any, q: Array) -> Array:
        """phi(q): (B, n) -> (B, k), see the module docstring."""
        columns = []
        for i, (periodic, angle) in enumerate(zip(self.periodic, self.angles, strict=True)):
            qi = q[:, i : i + 1]
            if not periodic:
                columns.append(qi)
            if periodic or (angle and self.settings.angle_features):
                columns += [xp.cos(qi), xp.sin(qi)]
        return xp.concat(columns, axis=-1)

    def _net(self, xp: Any, name: str, q: Array) -> Array:
        return mlp_apply(xp, self.params[name], self.features(xp, q), self._activations[name])

    def _square_factor(self, xp: Any, name: str, q: Array) -> Array:
        """L(q)^T L(q) with L the (n, n) reshaped network output: (B, n, n)."""
        factor = xp.reshape(self._net(xp, name, q), (q.shape[0], self.n, self.n))
        return xp.matrix_transpose(factor) @ factor

    # -- the four pH functions ----------------------------------------------------------
    def mass_inv(self, xp: Any, q: Array) -> Array:
        """M^-1(q) = L^T L + eps I: (B, n) -> (B, n, n), SPD with eigenvalues >= eps."""
        if "mass_inv" in self.settings.known:
            return self.system.mass_inv(xp, q)
        eye = diagonal_matrix(xp, q, [1.0] * self.n)
        return self._square_factor(xp, "mass_inv", q) + self.settings.eps * eye

    def potential(self, xp: Any, q: Array) -> Array:
        """V(q) = V_theta(q) - V_theta(0) + V_true(0) in J: (B, n) -> (B,)."""
        if "potential" in self.settings.known:
            return self.system.potential(xp, q)
        raw = self._net(xp, "potential", q)[:, 0]
        zero = self._net(xp, "potential", xp.zeros_like(q[:1]))[0, 0]
        return raw - zero + self.potential_at_zero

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
        diagonal = activation(xp, "softplus", self.params["damping"]["raw"])
        return eye * diagonal[None, None, :]
