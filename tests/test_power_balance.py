"""The power balance under strong damping, and p = M(q) qdot against qdot = M^-1(q) p.

For f = F grad H + G u with F = [[0, I], [-I, -D]], y = g^T dH/dp and d = dH/dp^T D dH/dp:

    dH/dt = grad H . f(z, u) = u^T y - d       for every z, u.

The contract kit checks this (and M^-1 SPD, D PSD) on every system and backend with the
declared parameter distributions (``test_power_balance[<system>-<backend>]``); here the
same check runs with every friction drawn from U(0.2, 2), so that d is far from zero.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from phbench import PortHamiltonian, default_registry
from phbench.testing.sampling import inputs, states
from phbench.testing.system_checks import check_power_balance

COUNT = 1_000
MakePH = Callable[..., PortHamiltonian]


def sampled_parameters(system: str, seed: int) -> dict[str, float]:
    """The plant's parameters drawn from its distributions, every friction from U(0.2, 2)
    so that the dissipation d is not negligible."""
    rng = np.random.default_rng(seed)
    parameters = default_registry().info("system", system).factory.sample_parameters(rng)
    for name in parameters:
        if name.startswith("friction"):
            parameters[name] = float(rng.uniform(0.2, 2.0))
    return parameters


@pytest.fixture(params=["planar", "torsional", "two_link"])
def ph(request: pytest.FixtureRequest, make_ph: MakePH, backend_name: str) -> PortHamiltonian:
    """A plant with random parameters and random damping on the backend, in float64."""
    return make_ph(request.param, backend_name, **sampled_parameters(request.param, seed=7))


def test_power_balance_with_strong_damping(ph: PortHamiltonian) -> None:
    """The kit's power-balance check at ~1,000 states, with d > 1e-2 typically where D > 0."""
    z = states(ph, count=COUNT // 2, seed=3)
    check_power_balance(ph, z, inputs(z.shape[0], ph.m), "strong damping")
    dissipated = ph.backend.to_numpy(ph.natural_dissipation(z))
    undamped = not np.any(ph.backend.to_numpy(ph.system.damping(ph.xp, z[:, : ph.n])))
    assert undamped or np.median(dissipated) > 1e-2, "d is negligible: the check is vacuous"


def random_states(ph: PortHamiltonian, seed: int) -> np.ndarray:
    """z = (q, p) with q ~ U(-2 pi, 2 pi), p ~ U(-5, 5): (COUNT, 2n)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2 * np.pi, 2 * np.pi, size=(COUNT, ph.n))
    p = rng.uniform(-5.0, 5.0, size=(COUNT, ph.n))
    return np.concatenate([q, p], axis=-1)


def test_momentum_inverts_velocity(ph: PortHamiltonian) -> None:
    """p = M(q) qdot inverts qdot = M^-1(q) p: momentum(q, velocity(z)) = p, and
    velocity(state(q, qdot)) = qdot."""
    backend = ph.backend
    z_np = random_states(ph, seed=2)
    z = backend.asarray(z_np)
    q = z[:, : ph.n]
    qdot = ph.velocity(z)
    np.testing.assert_allclose(
        backend.to_numpy(ph.momentum(q, qdot)), z_np[:, ph.n :], rtol=1e-10, atol=1e-12
    )
    np.testing.assert_allclose(
        backend.to_numpy(ph.velocity(ph.state(q, qdot))),
        backend.to_numpy(qdot),
        rtol=1e-10,
        atol=1e-12,
    )
