"""phbench's rollouts against equations of motion derived by hand, in Lagrangian form.

Each plant obeys M(q) qdd + C(q, qdot) qdot + dV/dq + D qdot = g u, the Euler-Lagrange
equations of the physics in its plugin's module docstring. Here M, C qdot and dV/dq are
written out from that physics, without phbench's core, and integrated by scipy's DOP853 at
rtol 1e-11; phbench's rk4 rollout, mapped to (q, qdot) by ph.velocity, must agree to 1e-6.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from phbench import PortHamiltonian
from phbench.backend import time_grid

BATCH = 4
MakePH = Callable[..., PortHamiltonian]
Simulate = Callable[..., Any]
#: qdd = acceleration(q, qdot, u, parameters) for one state: (n,), (n,), (m,) -> (n,).
Acceleration = Callable[[np.ndarray, np.ndarray, np.ndarray, dict[str, float]], np.ndarray]


def planar_acceleration(
    q: np.ndarray, qdot: np.ndarray, u: np.ndarray, params: dict[str, float]
) -> np.ndarray:
    """Point mass m on a massless rod l: m l^2 qdd + m g l sin q = b u."""
    m, length, b, g = params["mass"], params["length"], params["gain"], params["gravity"]
    return np.array([(b * u[0] - m * g * length * np.sin(q[0])) / (m * length**2)])


def torsional_acceleration(
    q: np.ndarray, qdot: np.ndarray, u: np.ndarray, params: dict[str, float]
) -> np.ndarray:
    """Pendulum on a torsional spring: J qdd + m g r sin q + k q + d qdot = u."""
    J, m, r, g = params["inertia"], params["mass"], params["radius"], params["gravity"]
    k, d = params["stiffness"], params["friction"]
    return np.array([(u[0] - m * g * r * np.sin(q[0]) - k * q[0] - d * qdot[0]) / J])


def two_link_acceleration(
    q: np.ndarray, qdot: np.ndarray, u: np.ndarray, params: dict[str, float]
) -> np.ndarray:
    """Double pendulum with q2 relative to link 1, joint springs and viscous friction.

    M = [[a + 2 b cos q2, c + b cos q2], [c + b cos q2, c]] with c = m2 lc2^2 + I2,
    a = m1 lc1^2 + m2 l1^2 + I1 + c, b = m2 l1 lc2; with h = b sin q2 the Coriolis and
    centrifugal terms are C qdot = [-h (2 qd1 qd2 + qd2^2), h qd1^2];
    V = (m1 lc1 + m2 l1) g (1 - cos q1) + m2 lc2 g (1 - cos(q1 + q2))
        + 1/2 k1 (q1 - r1)^2 + 1/2 k2 (q2 - r2)^2.
    """
    m1, m2, l1, g = params["mass1"], params["mass2"], params["length1"], params["gravity"]
    lc1, lc2, inertia1, inertia2 = (params[key] for key in ("com1", "com2", "inertia1", "inertia2"))
    k1, k2, r1, r2 = (params[key] for key in ("stiffness1", "stiffness2", "rest1", "rest2"))
    d1, d2 = params["friction1"], params["friction2"]
    c = m2 * lc2**2 + inertia2
    a = m1 * lc1**2 + m2 * l1**2 + inertia1 + c
    b = m2 * l1 * lc2
    q1, q2 = q
    qd1, qd2 = qdot
    mass = np.array([[a + 2 * b * np.cos(q2), c + b * np.cos(q2)], [c + b * np.cos(q2), c]])
    h = b * np.sin(q2)
    coriolis = np.array([-h * (2 * qd1 * qd2 + qd2**2), h * qd1**2])
    potential_gradient = np.array(
        [
            (m1 * lc1 + m2 * l1) * g * np.sin(q1) + m2 * lc2 * g * np.sin(q1 + q2) + k1 * (q1 - r1),
            m2 * lc2 * g * np.sin(q1 + q2) + k2 * (q2 - r2),
        ]
    )
    friction = np.array([d1 * qd1, d2 * qd2])
    return np.linalg.solve(mass, u - coriolis - potential_gradient - friction)


#: name -> (hand-derived qdd, parameters (all non-default), (horizon [s], rk4 dt [s])).
#: The rk4 error at these dt is ~1e-7 or less, ten times below the tolerance.
CASES: dict[str, tuple[Acceleration, dict[str, float], tuple[float, float]]] = {
    "planar": (
        planar_acceleration,
        {"mass": 1.3, "length": 0.8, "gain": 1.7, "gravity": 9.81},
        (5.0, 5e-3),
    ),
    "torsional": (
        torsional_acceleration,
        {
            "inertia": 1.2,
            "mass": 0.9,
            "radius": 1.1,
            "stiffness": 0.6,
            "friction": 0.3,
            "gravity": 9.81,
        },
        (5.0, 5e-3),
    ),
    # Chaotic: a 2 s horizon and dt = 1e-3, so that the amplified rk4 error stays ~1e-7.
    "two_link": (
        two_link_acceleration,
        {
            "mass1": 1.1,
            "mass2": 0.9,
            "length1": 1.2,
            "length2": 1.0,
            "com1": 0.55,
            "com2": 0.45,
            "inertia1": 0.12,
            "inertia2": 0.07,
            "stiffness1": 0.45,
            "stiffness2": 0.55,
            "rest1": 0.2,
            "rest2": -0.1,
            "friction1": 0.05,
            "friction2": 0.08,
            "gravity": 9.81,
        },
        (2.0, 1e-3),
    ),
}


def reference_rollout(
    acceleration: Acceleration,
    parameters: dict[str, float],
    ts: np.ndarray,
    q0: np.ndarray,
    qdot0: np.ndarray,
    u: np.ndarray,
) -> np.ndarray:
    """(q, qdot)(ts), shape (T, B, 2n), by DOP853 on the hand-derived equations."""
    batch, n = q0.shape

    def field(t: float, x: np.ndarray) -> np.ndarray:
        x = x.reshape(batch, 2, n)
        qdd = [acceleration(x[i, 0], x[i, 1], u[i], parameters) for i in range(batch)]
        return np.stack([x[:, 1], np.array(qdd)], axis=1).ravel()

    x0 = np.stack([q0, qdot0], axis=1).ravel()
    solution = solve_ivp(
        field, (ts[0], ts[-1]), x0, method="DOP853", t_eval=ts, rtol=1e-11, atol=1e-12
    )
    assert solution.success, solution.message
    return solution.y.T.reshape(len(ts), batch, 2 * n)


@pytest.mark.parametrize("system", list(CASES))
def test_rollout_matches_hand_derived_equations_of_motion(
    make_ph: MakePH, simulate: Simulate, backend_name: str, system: str
) -> None:
    """max over t, trajectories and coordinates of |(q, qdot)_phbench - (q, qdot)_scipy|
    < 1e-6 (rad, rad/s) under a constant nonzero input, rk4 in float64."""
    acceleration, parameters, (horizon, dt) = CASES[system]
    ph = make_ph(system, backend_name, **parameters)
    backend = ph.backend
    task = ph.system.task("swingup")
    rng = np.random.default_rng(3)
    q0 = rng.uniform(*task.q_limits(), size=(BATCH, ph.n))
    qdot0 = rng.uniform(*task.qdot_limits(), size=(BATCH, ph.n))
    u_np = rng.uniform(-2.0, 2.0, size=(BATCH, ph.m))
    z0 = ph.state(backend.asarray(q0), backend.asarray(qdot0))
    ts = time_grid(horizon, dt)
    flat = simulate(ph, ts, z0, backend.asarray(u_np)).reshape(-1, 2 * ph.n)
    q = backend.to_numpy(flat[:, : ph.n])
    qdot = backend.to_numpy(ph.velocity(flat))
    ours = np.concatenate([q, qdot], axis=-1).reshape(len(ts), BATCH, 2 * ph.n)
    reference = reference_rollout(acceleration, parameters, ts, q0, qdot0, u_np)
    error = np.max(np.abs(ours - reference))
    assert error < 1e-6, f"max |(q, qdot) - reference| = {error:.3g}"
