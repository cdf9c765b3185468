"""HNN: a Hamiltonian neural network with a learned input matrix and no damping.

For a plant with n coordinates and m inputs, state z = (q, p) in R^{2n}, the model is

    H(q, p) = h_theta(phi(q), p) - h_theta(phi(0), 0) + V_true(0)      (B, 2n) -> (B,)
    g(q)    = reshape(g_theta(phi(q)), (n, m))                          (B, n) -> (B, n, m)
    D(q)    = 0                                                         (B, n) -> (B, n, n)

with h_theta an MLP of the concatenated features [phi(q), p] (width k + n) with one linear
output, g_theta an MLP of phi(q) with n m linear outputs, and phi(q) (B, k) the coordinate
features of ``phbench.coordinate_features``: a periodic q_i as (cos q_i, sin q_i), a
non-periodic angle as (q_i / s, cos q_i, sin q_i), any other coordinate as q_i / s, with s
= ``coordinate_scale`` (default pi, so the +-2 pi task box maps to +-2); p enters as it is.
The anchor makes H(0, 0) = V_true(0), the true potential at q = 0, as ``NeuralPH``
anchors V (energies stay comparable with the plant's; H is otherwise defined only up to a
constant).

H has any form: no kinetic/potential split, no positive definiteness in p. So there is no
M^-1 and no factor of one that could start collapsed (``neural_ph``'s failure with a
square factor, whose gradient in a direction is proportional to the factor's size there):
the kinetic curvature d^2H/dp^2 (the role of M^-1) is whatever the initial network gives,
small and indefinite (on the built-in plants, seeds 0-2, median |eigenvalue| ~0.01 and a
negative eigenvalue at 38-86 % of 256 states), but H is linear in its last layer, whose
gradient is the hidden units' values whatever the curvature, so no direction is held back
by its own size. Bound by
``phbench.bind`` (structure ``hamiltonian``, ``phbench.Hamiltonian``) the model is

    f(z, u) = J grad H + G u,   J = [[0, I], [-I, 0]],   G = [[0], [g(q)]]

so H is conserved for u = 0, and dH/dt = u^T y with the passive output y = g^T dH/dp.

Parameters: {"hamiltonian": MLP layers (k + n, *hidden, 1), "input_matrix": MLP layers
(k, *hidden, n m)}, numpy at initialisation (the same numbers on every backend for a seed).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench import (
    LearnedModel,
    NetworkSettings,
    System,
    coordinate_feature_count,
    coordinate_features,
    diagonal_matrix,
    hookimpl,
    mlp_apply,
    mlp_init,
)

Array = Any
COMPONENTS: tuple[str, ...] = ("hamiltonian", "input_matrix")


class HNN(LearnedModel):
    """A learned Hamiltonian H(q, p) and input matrix g(q), D = 0 (see the module).

    Arguments:
        system: the true system: supplies n, m, ``periodic``, ``angles`` and V_true(0).
        settings: the architecture.
        params: the parameter tree (numpy or backend arrays) from ``init_params``.
    """

    name = "hnn"
    structure = "hamiltonian"
    Settings = NetworkSettings
    components = COMPONENTS

    @classmethod
    def init_params(cls, system: System, settings: NetworkSettings, seed: int) -> dict[str, Any]:
        """MLP layers of H and g (shapes in the module), drawn with PCG64 from ``seed``."""
        rng = np.random.default_rng(seed)
        k = coordinate_feature_count(system.periodic, system.angles)
        return {
            "hamiltonian": mlp_init(rng, (k + system.n, *settings.hidden, 1)),
            "input_matrix": mlp_init(rng, (k, *settings.hidden, system.n * system.m)),
        }

    def features(self, xp: Any, q: Array) -> Array:
        """phi(q): (B, n) -> (B, k), see the module docstring."""
        return coordinate_features(
            xp, q, self.periodic, self.angles, self.settings.coordinate_scale
        )

    def _energy_net(self, xp: Any, z: Array) -> Array:
        """h_theta([phi(q), p]): (B, 2n) -> (B,), before the anchor."""
        q, p = z[:, : self.n], z[:, self.n :]
        inputs = xp.concat([self.features(xp, q), p], axis=-1)
        return mlp_apply(xp, self.params["hamiltonian"], inputs, self.settings.activations())[:, 0]

    def hamiltonian(self, xp: Any, z: Array) -> Array:
        """H(z) = h_theta(z) - h_theta(0) + V_true(0) in J: (B, 2n) -> (B,)."""
        zero = self._energy_net(xp, xp.zeros_like(z[:1]))[0]
        return self._energy_net(xp, z) - zero + self.potential_at_zero

    def input_matrix(self, xp: Any, q: Array) -> Array:
        """g(q): (B, n) -> (B, n, m)."""
        out = mlp_apply(
            xp, self.params["input_matrix"], self.features(xp, q), self.settings.activations()
        )
        return xp.reshape(out, (q.shape[0], self.n, self.m))

    def damping(self, xp: Any, q: Array) -> Array:
        """D(q) = 0: (B, n) -> (B, n, n)."""
        return diagonal_matrix(xp, q, [0.0] * self.n)


@hookimpl
def phbench_models() -> list[type[LearnedModel]]:
    return [HNN]
