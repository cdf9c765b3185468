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

#: kit checks of this suite's matrix in the long tier (``make test-long``): ``sweep_run`` is
#: one policy run per system x controller x backend (32, minutes of JAX compiling); the
#: default suite runs it on torch through tests/test_plugin_kit.py (``check-plugin duffing``
#: with every built-in controller, the new-plugin skeletons with the built-in systems)
LONG_CHECKS = ("sweep_run",)


@pytest.hookimpl(tryfirst=True)  # before ``-m 'not long'`` deselects
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark the matrix's ``LONG_CHECKS`` cases ``long`` (kit items carry their ``case``)."""
    for item in items:
        if getattr(getattr(item, "case", None), "check", None) in LONG_CHECKS:
            item.add_marker(pytest.mark.long)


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
