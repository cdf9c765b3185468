"""softplus against numpy, and the forward-tangent MLP against finite differences of the
plain one."""

from __future__ import annotations

import numpy as np
import pytest

from phbench import default_registry
from phbench.errors import PhbenchError
from phbench.nn import ACTIVATIONS, mlp_apply, mlp_apply_with_tangents, mlp_init, softplus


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


@pytest.mark.parametrize("library", ["torch", "jax"])
@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_softplus_and_its_autodiff_derivative(library: str, dtype: str) -> None:
    """softplus = log(1 + e^x) to a unit in the last place, and its autodiff derivative is
    sigmoid(x) to full relative accuracy over [-80, 80], 1/2 at the tie x = 0 (on torch the
    backend namespace's fused kernel, on JAX the generic form)."""
    x = np.concatenate([np.linspace(-80.0, 80.0, 4001), [0.0]]).astype(dtype)
    if library == "torch":
        import torch

        xp = default_registry().backend("torch", dtype=dtype).xp

        leaf = torch.as_tensor(x).requires_grad_(True)
        value = softplus(xp, leaf)
        (slope,) = torch.autograd.grad(value.sum(), leaf)
        value, slope = value.detach().numpy(), slope.numpy()
    else:
        jax = pytest.importorskip("jax")
        jax.config.update("jax_enable_x64", True)
        import jax.numpy as jnp

        value = np.asarray(softplus(jnp, jnp.asarray(x)))
        slope = np.asarray(jax.vmap(jax.grad(lambda v: softplus(jnp, v)))(jnp.asarray(x)))
    eps = np.finfo(dtype).eps
    exact = np.logaddexp(x.astype(float), 0.0)
    np.testing.assert_array_less(np.abs(value - exact), eps * np.maximum(exact, 1.0))
    sigmoid = 1.0 / (1.0 + np.exp(-x.astype(float)))
    np.testing.assert_allclose(slope, sigmoid, rtol=4 * eps, atol=0)
    assert slope[-1] == 0.5
