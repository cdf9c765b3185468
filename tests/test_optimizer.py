"""An optimizer step whose gradient is not finite changes nothing, on both backends.

The loss sum((w - 1)^2) + sqrt(|s w_0|) is finite for every s, and its gradient is NaN at
s = 0 (d sqrt(x)/dx = inf at x = 0, times s = 0). A NaN step must leave the parameters, the
Adam moments and the cosine schedule as they were: steps [NaN, s=1, s=1] end where [s=1,
s=1] end.
"""

from __future__ import annotations

import numpy as np
import pytest

from phbench import default_registry
from phbench.optim import OptimizerSettings

SETTINGS = OptimizerSettings(lr=0.1, weight_decay=1e-3, steps=5, final_lr=1e-3, clip=10.0)
BACKENDS = ["torch", "jax"]


def run(backend_name: str, scales: list[float]) -> tuple[list[float], np.ndarray, int]:
    backend = default_registry().backend(backend_name, dtype="float64")
    xp = backend.xp

    def loss(params, scale):  # type: ignore[no-untyped-def]
        w = params["w"]
        return xp.sum((w - 1.0) ** 2) + xp.sqrt(xp.abs(scale * w[0]))

    optimizer = backend.optimizer(loss, backend.parameters({"w": np.array([3.0, -2.0])}), SETTINGS)
    losses = [optimizer.step(backend.asarray(np.float64(scale))) for scale in scales]
    final = backend.parameters_to_numpy(optimizer.params)["w"]
    return losses, final, optimizer.skipped


@pytest.mark.parametrize("backend_name", BACKENDS)
def test_a_step_with_a_nan_gradient_changes_nothing(backend_name: str) -> None:
    losses, final, skipped = run(backend_name, [0.0])
    assert np.isfinite(losses[0]) and skipped == 1
    np.testing.assert_array_equal(final, [3.0, -2.0])
    after_nan, end, skipped = run(backend_name, [0.0, 1.0, 1.0])
    clean, expected, none = run(backend_name, [1.0, 1.0])
    assert skipped == 1 and none == 0
    np.testing.assert_allclose(end, expected, rtol=1e-12)
    np.testing.assert_allclose(after_nan[1:], clean, rtol=1e-12)
    assert not np.allclose(expected, [3.0, -2.0])  # the finite steps did move w


def test_both_backends_skip_the_same_steps() -> None:
    scales = [1.0, 0.0, 1.0, 0.0, 0.0, 1.0]
    torch_run, jax_run = run("torch", scales), run("jax", scales)
    assert torch_run[2] == jax_run[2] == 3
    np.testing.assert_allclose(torch_run[1], jax_run[1], rtol=1e-10)


def run_rows(
    backend_name: str, rows: list[list[float]], dtype: str = "float64"
) -> tuple[list[float], np.ndarray, int, int]:
    """Steps of the row-mean loss sum((w - 1)^2) + mean_b sqrt(|s_b w_0|) with
    ``drop_rows``, one batch of scales s_b per step."""
    backend = default_registry().backend(backend_name, dtype=dtype)
    xp = backend.xp

    def loss(params, scales):  # type: ignore[no-untyped-def]
        w = params["w"]
        return xp.sum((w - 1.0) ** 2) + xp.mean(xp.sqrt(xp.abs(scales * w[0])))

    start = backend.parameters({"w": np.array([3.0, -2.0])})
    optimizer = backend.optimizer(loss, start, SETTINGS, drop_rows=True)
    losses = [optimizer.step(backend.asarray(np.array(scales))) for scales in rows]
    final = backend.parameters_to_numpy(optimizer.params)["w"]
    return losses, final, optimizer.skipped, optimizer.dropped


@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("backend_name", BACKENDS)
def test_drop_rows_leaves_out_the_rows_with_a_nan_gradient(backend_name: str, dtype: str) -> None:
    """A batch with a NaN row steps as the batch without it; only an all-NaN batch skips."""
    rtol = 1e-12 if dtype == "float64" else 1e-6
    losses, final, skipped, dropped = run_rows(backend_name, [[1.0, 0.0, 2.0], [0.0, 0.0]], dtype)
    kept_losses, expected, _, none = run_rows(backend_name, [[1.0, 2.0]], dtype)
    assert (skipped, dropped, none) == (1, 3, 0)
    np.testing.assert_allclose(final, expected, rtol=rtol)
    np.testing.assert_allclose(losses[0], kept_losses[0], rtol=rtol)
    # the skipped step reports the batch loss at the parameters it left unchanged
    np.testing.assert_allclose(losses[1], np.sum((final - 1.0) ** 2), rtol=rtol)
    assert not np.allclose(expected, [3.0, -2.0])


def test_both_backends_drop_the_same_rows() -> None:
    rows = [[1.0, 0.0, 2.0], [0.5, 0.5, 0.0], [0.0, 3.0, 1.0]]
    torch_run, jax_run = run_rows("torch", rows), run_rows("jax", rows)
    assert torch_run[3] == jax_run[3] == 3
    np.testing.assert_allclose(torch_run[1], jax_run[1], rtol=1e-10)
    np.testing.assert_allclose(torch_run[0], jax_run[0], rtol=1e-10)
