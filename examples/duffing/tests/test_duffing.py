"""The Duffing plant's own physics, beside the contract kit's generic checks."""

import numpy as np

from phbench import PortHamiltonian, default_registry


def test_restoring_force_is_linear_plus_cubic() -> None:
    """pdot = -(a x + b x^3) - c xdot + u at any state (here with u = 0.5 N)."""
    registry = default_registry()
    system = registry.system("duffing", linear=2.0, cubic=0.7, friction=0.1, mass=1.5)
    ph = PortHamiltonian(system, registry.reference_backend())
    x, p = np.array([-1.5, 0.2, 1.1]), np.array([0.3, -0.6, 0.9])
    z = ph.backend.asarray(np.stack([x, p], axis=1))
    field = ph.backend.to_numpy(ph.dynamics(z, ph.backend.asarray(np.full((3, 1), 0.5))))
    xdot = p / 1.5
    np.testing.assert_allclose(field[:, 0], xdot, rtol=1e-12)
    np.testing.assert_allclose(field[:, 1], -(2.0 * x + 0.7 * x**3) - 0.1 * xdot + 0.5, rtol=1e-12)
