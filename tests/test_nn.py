"""The forward-tangent MLP against finite differences of the plain one."""

from __future__ import annotations

import numpy as np
import pytest

from phbench.errors import PhbenchError
from phbench.nn import ACTIVATIONS, mlp_apply, mlp_apply_with_tangents, mlp_init


@pytest.mark.parametrize("hidden", [name for name in ACTIVATIONS if name != "linear"])
def test_tangents_are_directional_derivatives(hidden: str) -> None:
    rng = np.random.default_rng(0)
    layers = mlp_init(rng, [3, 16, 16, 2])
    activations = (hidden, "tanh", "linear")
    x = rng.normal(size=(5, 3))
    directions = [rng.normal(size=(5, 3)) for _ in range(2)]
    out, tangents = mlp_apply_with_tangents(np, layers, x, directions, activations)
    np.testing.assert_allclose(out, mlp_apply(np, layers, x, activations), rtol=1e-12)
    step = 1e-6
    for direction, tangent in zip(directions, tangents, strict=True):
        plus = mlp_apply(np, layers, x + step * direction, activations)
        minus = mlp_apply(np, layers, x - step * direction, activations)
        np.testing.assert_allclose(tangent, (plus - minus) / (2 * step), rtol=1e-6, atol=1e-8)


def test_tangents_need_one_activation_per_layer() -> None:
    layers = mlp_init(np.random.default_rng(0), [1, 4, 1])
    with pytest.raises(PhbenchError, match="2 layers need 2 activations"):
        mlp_apply_with_tangents(np, layers, np.zeros((1, 1)), [np.ones((1, 1))], ("tanh",))
