"""The JAX backend's native weight-gradient kernel: the product it computes, its derivatives
(first order, reverse over reverse, forward over reverse) against jnp's matmul, when it is
used, and that it can be turned off."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

jax = pytest.importorskip("jax")
jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
from phbench_plugins.backends import native_kernels  # noqa: E402

pytestmark = pytest.mark.skipif(
    shutil.which(os.environ.get("CXX", "g++")) is None, reason="no C++ compiler to build it"
)


def test_the_kernel_builds_where_a_compiler_is() -> None:
    assert native_kernels.native_available()


@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize(
    "rows, k, n",
    [(300, 64, 64), (513, 2, 64), (7, 13, 40), (1, 1, 1), (260, 9, 17)],
)
def test_weight_gradient_is_x_transpose_g(dtype: str, rows: int, k: int, n: int) -> None:
    """Whole blocks, partial row blocks, one-vector and scalar column tails, a batch over
    one chunk of 256 rows: x^T g to the dtype's rounding of a sum of `rows` products."""
    rng = np.random.default_rng(rows + k + n)
    x, g = rng.standard_normal((rows, k)), rng.standard_normal((rows, n))
    native = native_kernels.native_weight_gradient(jnp.asarray(x, dtype), jnp.asarray(g, dtype))
    exact = x.T @ g
    tolerance = 8 * np.finfo(dtype).eps * np.sqrt(rows) * (np.abs(x).T @ np.abs(g))
    assert native.dtype == dtype and native.shape == (k, n)
    np.testing.assert_array_less(np.abs(np.asarray(native, float) - exact), tolerance + 1e-300)


def two_layer_loss(matmul, x, w):  # type: ignore[no-untyped-def]
    return jnp.sum(jnp.tanh(matmul(jnp.tanh(matmul(x, w)), w)) ** 2)


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_derivatives_through_the_kernel_match_jnp_matmul(
    dtype: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(native_kernels.NATIVE_ENV, "1")
    rng = np.random.default_rng(0)
    x = jnp.asarray(rng.standard_normal((300, 64)), dtype)
    w = jnp.asarray(rng.standard_normal((64, 64)) / 8, dtype)
    assert native_kernels.uses_native(x, w)

    def reference(x, w):  # type: ignore[no-untyped-def]
        return two_layer_loss(jnp.matmul, x, w)

    def native(x, w):  # type: ignore[no-untyped-def]
        return two_layer_loss(native_kernels.matmul, x, w)

    def gradient_norm(loss):  # type: ignore[no-untyped-def]
        return lambda x, w: jnp.sum(jax.grad(loss, argnums=0)(x, w) ** 2)

    def forward_over_reverse(loss):  # type: ignore[no-untyped-def]
        return jax.jvp(lambda v: jax.grad(loss, argnums=1)(x, v), (w,), (w,))[1]

    rtol = 2e-4 if dtype == "float32" else 1e-11
    pairs = [
        (jax.jit(jax.grad(reference, argnums=(0, 1))), jax.jit(jax.grad(native, argnums=(0, 1)))),
        (
            jax.jit(jax.grad(gradient_norm(reference), argnums=(0, 1))),
            jax.jit(jax.grad(gradient_norm(native), argnums=(0, 1))),
        ),
    ]
    for expected_fn, native_fn in pairs:
        for expected, got in zip(expected_fn(x, w), native_fn(x, w), strict=True):
            np.testing.assert_allclose(
                got, expected, rtol=rtol, atol=rtol * jnp.max(jnp.abs(expected))
            )
    # entries near zero come from cancelling sums: in float32 their relative error follows the
    # summation order (threads), so the tolerance is relative to the array's scale, as above
    expected = forward_over_reverse(reference)
    np.testing.assert_allclose(
        forward_over_reverse(native),
        expected,
        rtol=rtol,
        atol=rtol * jnp.max(jnp.abs(expected)),
    )


def test_only_narrow_whole_vector_layers_use_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(native_kernels.NATIVE_ENV, "1")

    def uses(shape_a: tuple[int, ...], shape_b: tuple[int, ...], dtype: str = "float32") -> bool:
        return native_kernels.uses_native(jnp.zeros(shape_a, dtype), jnp.zeros(shape_b, dtype))

    assert (
        uses((1024, 64), (64, 64))
        and uses((128, 2), (2, 64))
        and uses((8, 64), (64, 16), "float64")
    )
    assert not uses((1024, 64), (64, 1))  # one output column
    assert not uses((1024, 50), (50, 50))  # a column tail
    assert not uses((1024, 300), (300, 320))  # wide: XLA's dot is close to its forward rate
    assert not uses((4, 1024, 64), (64, 64))  # batched
    assert not uses((1024, 64), (64, 64), "int32")


def test_by_default_only_a_cpu_with_avx512_uses_it(monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernel's 64-byte vectors spill on a CPU without AVX-512, where XLA's dot is faster
    (benchmarks/README.md): unset, the setting follows the CPU's flags."""
    layer = (jnp.ones((8, 64)), jnp.ones((64, 64)))
    monkeypatch.delenv(native_kernels.NATIVE_ENV, raising=False)
    flags = Path("/proc/cpuinfo").read_text().split()
    assert native_kernels.wide_vectors() == ("avx512f" in flags)
    assert native_kernels.uses_native(*layer) == native_kernels.wide_vectors()
    monkeypatch.setenv(native_kernels.NATIVE_ENV, "1")
    assert native_kernels.uses_native(*layer)
    monkeypatch.setenv(native_kernels.NATIVE_ENV, "0")
    assert not native_kernels.uses_native(*layer)


def test_turned_off_it_is_jnp_matmul() -> None:
    code = (
        "import jax.numpy as jnp;"
        "from phbench_plugins.backends import native_kernels as k;"
        "print(k.native_available(), k.uses_native(jnp.ones((8, 64)), jnp.ones((64, 64))))"
    )
    environment = {**os.environ, native_kernels.NATIVE_ENV: "0"}
    result = subprocess.run(
        [sys.executable, "-c", code], env=environment, capture_output=True, text=True, check=True
    )
    assert result.stdout.split() == ["False", "False"]
