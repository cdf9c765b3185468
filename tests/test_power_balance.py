"""The port-Hamiltonian structure at random states: power balance, SPD mass, PSD damping.

For f = F grad H + G u with F = [[0, I], [-I, -D]], y = g^T dH/dp and d = dH/dp^T D dH/dp:

    dH/dt = grad H . f(z, u) = u^T y - d       for every z, u.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from phbench import PortHamiltonian, default_registry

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


def random_states_and_inputs(ph: PortHamiltonian, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """z = (q, p) with q ~ U(-2 pi, 2 pi), p ~ U(-5, 5); u ~ U(-3, 3): (COUNT, 2n), (COUNT, m)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2 * np.pi, 2 * np.pi, size=(COUNT, ph.n))
    p = rng.uniform(-5.0, 5.0, size=(COUNT, ph.n))
    u = rng.uniform(-3.0, 3.0, size=(COUNT, ph.m))
    return np.concatenate([q, p], axis=-1), u


def test_power_balance(ph: PortHamiltonian) -> None:
    """grad H . f(z, u) = u^T y - d to 1e-9 at 1,000 random (z, u), with d > 0 where D > 0."""
    backend = ph.backend
    z_np, u_np = random_states_and_inputs(ph, seed=0)
    z, u = backend.asarray(z_np), backend.asarray(u_np)
    rate = backend.to_numpy(ph.hamiltonian_rate(z, u))
    supplied = np.sum(u_np * backend.to_numpy(ph.passive_output(z)), axis=-1)
    dissipated = backend.to_numpy(ph.natural_dissipation(z))
    np.testing.assert_allclose(rate, supplied - dissipated, rtol=0.0, atol=1e-9)
    assert np.all(dissipated >= 0.0)
    undamped = not np.any(backend.to_numpy(ph.system.damping(ph.xp, z[:, : ph.n])))
    assert undamped or np.median(dissipated) > 1e-2, "d is negligible: the check is vacuous"


def test_mass_inverse_is_spd_and_damping_is_psd(ph: PortHamiltonian) -> None:
    """M^-1(q) = M^-1(q)^T with eigenvalues > 0, D(q) = D(q)^T with eigenvalues >= 0."""
    z, _ = random_states_and_inputs(ph, seed=1)
    q = ph.backend.asarray(z[:, : ph.n])
    for name, matrix, lowest in [
        ("M^-1", ph.system.mass_inv(ph.xp, q), 1e-12),
        ("D", ph.system.damping(ph.xp, q), 0.0),
    ]:
        value = ph.backend.to_numpy(matrix)
        assert value.shape == (COUNT, ph.n, ph.n), name
        np.testing.assert_allclose(value, np.swapaxes(value, -1, -2), rtol=1e-12, err_msg=name)
        eigenvalues = np.linalg.eigvalsh(value)
        assert np.min(eigenvalues) >= lowest, f"{name}: smallest eigenvalue {eigenvalues.min()}"


def test_momentum_inverts_velocity(ph: PortHamiltonian) -> None:
    """p = M(q) qdot inverts qdot = M^-1(q) p: momentum(q, velocity(z)) = p, and
    velocity(state(q, qdot)) = qdot."""
    backend = ph.backend
    z_np, _ = random_states_and_inputs(ph, seed=2)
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
