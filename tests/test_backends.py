"""What the core asks of a backend instead of its name: the no-graph context, the thread
limit of a sweep worker, a namespace's own kernels, and the reference backend."""

from __future__ import annotations

import os

import numpy as np
import pytest

from phbench import default_registry
from phbench.nn import softplus
from phbench.registry import REFERENCE_BACKEND
from phbench.sweep.executors import THREAD_LIMITS, limit_threads


def test_no_graph_records_no_gradient_but_grad_still_works(backend_name: str) -> None:
    backend = default_registry().backend(backend_name)
    params = backend.parameters({"w": np.array([2.0])})
    x = backend.asarray(np.array([[0.5], [1.5]]))
    with backend.no_graph():
        y = params["w"] * x
        slope = backend.grad(lambda v: v**3, x)
    assert not getattr(y, "requires_grad", False)
    np.testing.assert_allclose(backend.to_numpy(slope), [[0.75], [6.75]], rtol=1e-12)


def test_limit_threads_asks_every_backend(monkeypatch: pytest.MonkeyPatch) -> None:
    """The worker's thread limit: BLAS by environment, each backend by its hook."""
    import torch

    threads = torch.get_num_threads()
    for name in (*THREAD_LIMITS, "XLA_FLAGS"):
        monkeypatch.delenv(name, raising=False)
    try:
        limit_threads()
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(threads)
    assert all(os.environ[name] == "1" for name in THREAD_LIMITS)
    assert "intra_op_parallelism_threads=1" in os.environ["XLA_FLAGS"]


def test_a_namespace_kernel_replaces_the_generic_softplus() -> None:
    """``nn.softplus`` calls ``xp.softplus`` where the namespace has one."""

    class Namespace:
        def __init__(self) -> None:
            self.calls = 0

        def softplus(self, x: np.ndarray) -> np.ndarray:
            self.calls += 1
            return np.logaddexp(x, 0.0)

    xp, x = Namespace(), np.linspace(-5.0, 5.0, 11)
    np.testing.assert_allclose(softplus(xp, x), softplus(np, x), rtol=1e-12)
    assert xp.calls == 1


def test_reference_backend_is_float64_on_the_cpu() -> None:
    backend = default_registry().reference_backend()
    assert (backend.name, backend.dtype, backend.device) == (REFERENCE_BACKEND, "float64", "cpu")
