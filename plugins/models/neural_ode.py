"""NeuralODE: an unstructured neural vector field, the baseline without energy.

For a plant with n coordinates and m inputs, state z = (q, p) in R^{2n}, the model is

    f(z, u) = f_theta([phi(q), p, u])        z (B, 2n), u (B, m) -> (B, 2n)

with f_theta an MLP of the concatenated features (width k + n + m) with 2n linear outputs,
and phi(q) (B, k) the coordinate features of ``phbench.coordinate_features``: a periodic
q_i as (cos q_i, sin q_i), a non-periodic angle as (q_i / s, cos q_i, sin q_i), any other
coordinate as q_i / s, with s = ``coordinate_scale`` (default pi, so the +-2 pi task box
maps to +-2); p and u enter as they are.

There is no Hamiltonian, no passive output and no relation between qdot and p: bound by
``phbench.bind`` (structure ``vector_field``, ``phbench.VectorField``) the model only
gives ``dynamics(z, u)``, so only controllers that need no structure apply to it.

The last layer starts at zero, so the initial model is f = 0 (every state at rest): a
random last layer would give a random vector field of the size of the hidden units, whose
rollouts (``loss = "rollout"``) can grow fast enough over the window to give huge first
losses and gradients; from f = 0 the first loss is the data's own rate of change, and the
gradient of the last layer (the hidden units' values) is nonzero, so training moves off
zero from the first step. The zero layer is not a collapsed factor (``neural_ph``'s
failure with a square factor of M^-1, whose gradient in a direction is proportional to the
factor's size there): f is linear in it, and there is no M^-1 to condition, since qdot is
learned directly as the first n outputs of f.

Parameters: {"vector_field": MLP layers (k + n + m, *hidden, 2n)}, numpy at initialisation
(the same numbers on every backend for a seed).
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
    hookimpl,
    mlp_apply,
    mlp_init,
)

Array = Any


class NeuralODE(LearnedModel):
    """A learned vector field f(z, u), no structure (see the module).

    Arguments:
        system: the true system: supplies n, m, ``periodic`` and ``angles``.
        settings: the architecture.
        params: the parameter tree (numpy or backend arrays) from ``init_params``.
    """

    name = "neural_ode"
    structure = "vector_field"
    Settings = NetworkSettings
    components = ("vector_field",)

    @classmethod
    def init_params(cls, system: System, settings: NetworkSettings, seed: int) -> dict[str, Any]:
        """MLP layers of f (shapes in the module), the last one zero, drawn with PCG64 from
        ``seed``."""
        rng = np.random.default_rng(seed)
        n, m = system.n, system.m
        k = coordinate_feature_count(system.periodic, system.angles)
        sizes = (k + n + m, *settings.hidden, 2 * n)
        return {"vector_field": mlp_init(rng, sizes, zero_last=True)}

    def vector_field(self, xp: Any, z: Array, u: Array) -> Array:
        """f(z, u): z (B, 2n), u (B, m) -> (B, 2n)."""
        q, p = z[:, : self.n], z[:, self.n :]
        features = coordinate_features(
            xp, q, self.periodic, self.angles, self.settings.coordinate_scale
        )
        inputs = xp.concat([features, p, u], axis=-1)
        return mlp_apply(xp, self.params["vector_field"], inputs, self.settings.activations())


@hookimpl
def phbench_models() -> list[type[LearnedModel]]:
    return [NeuralODE]
