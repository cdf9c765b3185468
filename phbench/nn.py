"""Backend-agnostic neural networks: parameters as nested dicts/lists of arrays.

A multilayer perceptron with layer sizes (d_0, d_1, ..., d_L) has parameters
``[{"w": (d_{k-1}, d_k), "b": (d_k,)} for k = 1..L]`` and computes

    h_0 = x,   h_k = act_k(h_{k-1} W_k + b_k),   output h_L

with ``act_k`` one of ``tanh``, ``softplus``, ``relu`` or ``linear``. Parameters are created
in numpy (so every backend starts from the same numbers for a seed) and converted with
``Backend.parameters``; the forward pass is written against the array namespace ``xp``
(products by ``xp.matmul``: the JAX backend's namespace gives it a native weight gradient,
``phbench_plugins.backends.native_kernels``).
Initialisation: W_k, b_k ~ U(-1/sqrt(d_{k-1}), 1/sqrt(d_{k-1})) (PyTorch's default for
``nn.Linear``); ``zero_last=True`` starts the last layer at zero.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from phbench.errors import PhbenchError

Array = Any
ACTIVATIONS = ("tanh", "softplus", "relu", "linear")


def mlp_init(
    rng: np.random.Generator, sizes: Sequence[int], *, zero_last: bool = False
) -> list[dict[str, np.ndarray]]:
    """Numpy parameters of an MLP with layer sizes ``sizes`` (input first, output last)."""
    if len(sizes) < 2:
        raise PhbenchError(f"an MLP needs an input and an output size, got {list(sizes)}")
    layers = []
    for k, (fan_in, fan_out) in enumerate(itertools.pairwise(sizes)):
        bound = 1.0 / np.sqrt(fan_in)
        w = rng.uniform(-bound, bound, size=(fan_in, fan_out))
        b = rng.uniform(-bound, bound, size=(fan_out,))
        if zero_last and k == len(sizes) - 2:
            w, b = np.zeros_like(w), np.zeros_like(b)
        layers.append({"w": w, "b": b})
    return layers


def activation(xp: Any, name: str, x: Array) -> Array:
    """Apply the named activation (softplus: see ``softplus``)."""
    if name == "tanh":
        return xp.tanh(x)
    if name == "softplus":
        return softplus(xp, x)
    if name == "relu":
        return xp.maximum(x, xp.zeros_like(x))
    if name == "linear":
        return x
    raise PhbenchError(f"unknown activation {name!r} (known: {', '.join(ACTIVATIONS)})")


def softplus(xp: Any, x: Array) -> Array:
    """softplus(x) = log(1 + e^x), whose derivative is sigmoid(x).

    The namespace's own ``xp.softplus`` where it has one (a backend's fused kernel, see
    ``Backend.xp``). Otherwise max(x, 0) + log(1 + e^-|x|), a form that never overflows.
    Its error is within a unit in the last place of the result plus, below x = 0, the
    absolute rounding of 1 + e^-|x| (6e-8 in float32, 1.1e-16 in float64): where e^-|x| is
    smaller, the result is max(x, 0), so softplus(x) is 0 below about x = -17 (float32) or
    -37 (float64) instead of e^x. It avoids the log1p and NaN select of ``logaddexp``, which
    on XLA's CPU backend take 1.3x-1.6x as long per element (in the peer problem's compiled
    step, 135 against 82-101 us per 1024 x 64 array, where softplus was a fifth of the kernel
    time: ``benchmarks/README.md``). max(x, 0) and |x| are selects on x > 0, so autodiff
    gives softplus' = sigmoid with full relative accuracy for every x: 1 - e^-x / (1 + e^-x)
    above 0, e^x / (1 + e^x) at and below 0 (1/2 at 0, where jnp.maximum's derivative at the
    tie would leave a layer that starts at zero, ``zero_last``, without gradient). In an
    eager library the same form can cost a third of a training step (the selects and their
    backward), hence a backend's own kernel where it has one.
    """
    fused = getattr(xp, "softplus", None)
    if fused is not None:
        return fused(x)
    positive = x > 0
    magnitude = xp.where(positive, x, -x)
    return xp.where(positive, x, xp.zeros_like(x)) + xp.log(1.0 + xp.exp(-magnitude))


def softplus_with_slope_floor(
    xp: Any, x: Array, stop_gradient: Callable[[Array], Array], floor: float
) -> Array:
    """softplus(x) in value, with derivative sigmoid(x) + floor * sigmoid(-x) >= floor.

    Written as softplus(x) + floor * (r - stop_gradient(r)), r = x - softplus(x) = -softplus(-x),
    whose derivative is sigmoid(-x): the added term is exactly 0 in value, and the derivative
    is softplus' own where x >> 0 (sigmoid(-x) -> 0) and ``floor`` where softplus is
    saturated (x << 0, sigmoid(x) -> 0). A positive output (a damping gain above its
    floor) driven deep into saturation then still gets a gradient of order ``floor`` and
    can grow again when the loss asks for it; plain softplus passes e^x (5.6e-9 at x = -19).
    ``stop_gradient``: the backend's (``Backend.stop_gradient``).
    """
    value = softplus(xp, x)
    rest = x - value
    return value + floor * (rest - stop_gradient(rest))


def mlp_apply(
    xp: Any, layers: Sequence[dict[str, Array]], x: Array, activations: Sequence[str]
) -> Array:
    """The MLP's output for inputs x of shape (B, d_0): shape (B, d_L).

    ``activations`` has one entry per layer (the last one is usually ``linear``).
    """
    if len(activations) != len(layers):
        raise PhbenchError(f"{len(layers)} layers need {len(layers)} activations")
    h = x
    for layer, name in zip(layers, activations, strict=True):
        h = activation(xp, name, xp.matmul(h, layer["w"]) + layer["b"])
    return h


def activation_slope(xp: Any, name: str, pre: Array, out: Array) -> Array | None:
    """act'(pre) from the pre-activation and the output ``out = act(pre)``; None if linear.

    softplus' = sigmoid(pre) = e^(pre - softplus(pre)), tanh' = 1 - tanh^2, relu' = 1[pre > 0].
    """
    if name == "softplus":
        return xp.exp(pre - out)
    if name == "tanh":
        return 1.0 - out**2
    if name == "relu":
        return xp.where(pre > 0, xp.ones_like(pre), xp.zeros_like(pre))
    if name == "linear":
        return None
    raise PhbenchError(f"unknown activation {name!r} (known: {', '.join(ACTIVATIONS)})")


def mlp_apply_with_tangents(
    xp: Any,
    layers: Sequence[dict[str, Array]],
    x: Array,
    tangents: Sequence[Array],
    activations: Sequence[str],
) -> tuple[Array, list[Array]]:
    """The MLP's output h_L (B, d_L) and its directional derivatives, in one forward pass.

    Each tangent v (B, d_0) is a direction dx of the inputs; it is carried through the
    layers as v_k = act_k'(a_k) * (v_{k-1} W_k) (forward-mode differentiation, 2-D matmuls
    only), so the returned v_L = (d h_L / d x) v. With v = d x / d q_i for each coordinate
    q_i this gives the Jacobian of the output with respect to q column by column, without
    autodiff inside the caller (the caller's own gradient stays first order).
    """
    if len(activations) != len(layers):
        raise PhbenchError(f"{len(layers)} layers need {len(layers)} activations")
    h, carried = x, list(tangents)
    for layer, name in zip(layers, activations, strict=True):
        pre = xp.matmul(h, layer["w"]) + layer["b"]
        h = activation(xp, name, pre)
        slope = activation_slope(xp, name, pre, h)
        carried = [
            xp.matmul(v, layer["w"]) if slope is None else slope * xp.matmul(v, layer["w"])
            for v in carried
        ]
    return h, carried


def tree_map(fn: Any, tree: Any) -> Any:
    """Apply fn to every leaf of a nested dict/list/tuple; keeps the structure."""
    if isinstance(tree, dict):
        return {key: tree_map(fn, value) for key, value in tree.items()}
    if isinstance(tree, list | tuple):
        return type(tree)(tree_map(fn, value) for value in tree)
    return fn(tree)


def tree_leaves(tree: Any) -> list[Any]:
    """The leaves of a nested dict/list/tuple in a fixed order (dict keys in insertion order)."""
    if isinstance(tree, dict):
        return [leaf for value in tree.values() for leaf in tree_leaves(value)]
    if isinstance(tree, list | tuple):
        return [leaf for value in tree for leaf in tree_leaves(value)]
    return [tree]


def flatten_tree(tree: Any, prefix: str = "") -> dict[str, np.ndarray]:
    """A nested dict/list of arrays as {"a/0/w": numpy leaf} (the keys of an ``.npz``)."""
    if isinstance(tree, dict):
        items: Any = tree.items()
    elif isinstance(tree, list | tuple):
        items = enumerate(tree)
    else:
        return {prefix: np.asarray(tree)}
    flat: dict[str, np.ndarray] = {}
    for key, value in items:
        flat |= flatten_tree(value, f"{prefix}/{key}" if prefix else str(key))
    return flat


def unflatten_tree(flat: dict[str, np.ndarray]) -> dict[str, Any]:
    """The inverse of ``flatten_tree``: integer path parts become list indices."""
    root: dict[str, Any] = {}
    for path, value in flat.items():
        node = root
        parts = path.split("/")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return _lists(root)


def _lists(node: Any) -> Any:
    if not isinstance(node, dict):
        return node
    if node and all(key.isdigit() for key in node):
        return [_lists(node[str(i)]) for i in range(len(node))]
    return {key: _lists(value) for key, value in node.items()}
