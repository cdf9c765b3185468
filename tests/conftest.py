"""Shared physics fixtures: pH systems bound to backends, and forward rollouts.

The plugin contract kit runs here over every registered system x controller x backend
(``test_closed_loop[torsional-oes-jax]``, ...), as it does in any plugin package.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from phbench import Backend, PortHamiltonian, default_registry
from phbench.simulate import constant_input_rollout

pytest_plugins = ["phbench.testing.plugin"]
MakePH = Callable[..., PortHamiltonian]
Simulate = Callable[..., Any]


@pytest.fixture(scope="session")
def make_ph() -> MakePH:
    """make_ph(system, backend, dtype="float64", **parameters): a PortHamiltonian.

    One backend instance per (backend, dtype) for the whole session.
    """
    registry = default_registry()
    backends: dict[tuple[str, str], Backend] = {}

    def make(
        system: str, backend: str, dtype: str = "float64", **parameters: float
    ) -> PortHamiltonian:
        key = (backend, dtype)
        if key not in backends:
            backends[key] = registry.backend(backend, dtype=dtype)
        return PortHamiltonian(registry.system(system, **parameters), backends[key])

    return make


@pytest.fixture(params=["torch", "jax"])
def backend_name(request: pytest.FixtureRequest) -> str:
    """Every built-in backend, by plugin name."""
    return request.param


@pytest.fixture(scope="session")
def simulate() -> Simulate:
    """simulate(ph, ts, z0, u, **solver): z(ts) (T, B, 2n) under constant u.

    ``solver`` goes to ``constant_input_rollout`` (method, rtol, atol); rk4 by default.

    Forward only: on torch the rollout runs under ``torch.no_grad`` so no autodiff graph
    of the whole trajectory is kept (the per-step grad H is still taken).
    """

    def run(ph: PortHamiltonian, ts: np.ndarray, z0: Any, u: Any, **solver: Any) -> Any:
        with ph.backend.no_graph():
            return constant_input_rollout(ph, ts, **solver)(z0, u)

    return run
