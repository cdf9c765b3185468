"""``neural``: an unstructured neural policy u = pi(t, z), no passivity by construction.

pi: (2n + 1) -> 64 softplus -> 64 softplus -> m (linear output), input (q, p, t) with
periodic q_i as (cos q_i, sin q_i), the same normalised features as the injected damping
K*(t, z) of ``oes``, and u = s_u * pi with s_u the torque unit of
``phbench.input_scales`` (the same treatment as the added potential of
``oes``). The last layer starts at zero, so training starts from the natural dynamics
(u = 0). u in the model's input units (N m for torques). It needs only the design model's
vector field (``needs_structure = "vector_field"``), so it trains on any learned model.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench import (
    Controller,
    PortHamiltonian,
    Task,
    hookimpl,
    input_scales,
    mlp_apply,
    mlp_init,
    periodic_flags,
    state_features,
    state_width,
)

Array = Any
ACTIVATIONS = ("softplus", "softplus", "linear")


class NeuralPolicy(Controller):
    name = "neural"
    passive = False
    settings_used = frozenset({"hidden"})
    needs_structure = "vector_field"
    constants = ("scales",)

    def init_params(self, rng: np.random.Generator, ph: PortHamiltonian, task: Task) -> Any:
        width = self.settings.hidden
        inputs = state_width(periodic_flags(ph), with_time=True)
        policy = mlp_init(rng, [inputs, width, width, ph.m], zero_last=True)
        return {"policy": policy, "scales": input_scales(ph, task)}

    def control(self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        scales = params["scales"]
        features = state_features(ph.xp, t, z, periodic_flags(ph), scales)
        return scales["torque"] * mlp_apply(ph.xp, params["policy"], features, ACTIVATIONS)


@hookimpl
def phbench_controllers() -> list[type[Controller]]:
    return [NeuralPolicy]
