"""The peer problem of ``benchmarks.peer_problem`` is the peer's problem: phbench's first
loss (the loss its first optimizer step reports, the ``first_loss`` column) equals the one
torchdyn's side computes where torchdyn is installed, and an independent numpy evaluation
of the same objective (the closed loop, rk4 and the likelihood cost written out here) on the
same initial parameters and states.

The numpy side, in float64 on the state x = (q, p, c) with B rows:

    u = -dV*/dq - K*(q, p) p / J,
    q' = p / J,  p' = -k q - m g r sin q - d p / J + u,  c' = |u|,

with the torsional pendulum's J = 1 kg m^2, m = 1 kg, r = 1 m, k = 0.5 N m/rad,
d = 0.01 N m s/rad, g = 9.81 m/s^2; 29 rk4 steps of 3/29 s (Kutta's 3/8 rule, phbench's
tableau); the cost

    L = mean_i [ (q_T^2 + p_T^2) / (2 sigma^2) + log(2 pi sigma^2) ] + eta mean_i c_T,

sigma^2 = 1e-3, eta = 0.01: the negative log-likelihood of z_T under N(0, sigma^2 I) in two
coordinates plus the weighted L1 effort.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from benchmarks import peer_problem
from benchmarks.harness import start

BATCH = 8  # small, and the tableaus (3/8 rule, classic) differ by 1.6e-5 relative here
RELATIVE = 1e-4
INERTIA, MASS, RADIUS, STIFFNESS, FRICTION, GRAVITY = 1.0, 1.0, 1.0, 0.5, 0.01, 9.81
SIGMA2, ETA = 1e-3, 0.01
STEPS, STEP_S = 29, 3.0 / 29


def layer_activation(name: str, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a(h), a'(h)) elementwise: softplus log(1 + e^h) with slope 1 / (1 + e^-h), tanh with
    slope 1 - tanh^2, or the identity with slope 1."""
    if name == "softplus":
        return np.logaddexp(h, 0.0), 1.0 / (1.0 + np.exp(-h))
    if name == "tanh":
        value = np.tanh(h)
        return value, 1.0 - value**2
    return h, np.ones_like(h)


def network(
    layers: list[dict[str, np.ndarray]], names: tuple[str, ...], x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(y, dy/dx_0): the MLP y = a_L(... a_1(x W_1 + b_1) ...) of x (B, k) and its derivative
    along the first input (chain rule: t_l = (t_{l-1} W_l) * a_l'(h_l), t_0 = e_0), (B, out)
    each."""
    tangent = np.zeros_like(x)
    tangent[:, 0] = 1.0
    for layer, name in zip(layers, names, strict=True):
        h = x @ layer["w"] + layer["b"]
        x, slope = layer_activation(name, h)
        tangent = (tangent @ layer["w"]) * slope
    return x, tangent


def closed_loop(params: dict[str, Any], x: np.ndarray) -> np.ndarray:
    """d/dt (q, p, c), shape (B, 3), of the peer problem's closed loop (module docstring)."""
    q, p = x[:, :1], x[:, 1:2]
    _, dv_dq = network(params["potential"], peer_problem.POTENTIAL_ACTIVATIONS, q)
    gains, _ = network(params["damping"], peer_problem.DAMPING_ACTIVATIONS, x[:, :2])
    u = -dv_dq - gains * p / INERTIA
    dq = p / INERTIA
    dp = -STIFFNESS * q - MASS * GRAVITY * RADIUS * np.sin(q) - FRICTION * p / INERTIA + u
    return np.concatenate([dq, dp, np.abs(u)], axis=1)


def final_state(params: dict[str, Any], z0: np.ndarray) -> np.ndarray:
    """x_T (B, 3) after ``STEPS`` rk4 steps (3/8 rule) of ``STEP_S`` from (z0, c = 0)."""
    x = np.concatenate([z0, np.zeros((len(z0), 1))], axis=1)
    h = STEP_S
    for _ in range(STEPS):
        k1 = closed_loop(params, x)
        k2 = closed_loop(params, x + h * k1 / 3)
        k3 = closed_loop(params, x + h * (k2 - k1 / 3))
        k4 = closed_loop(params, x + h * (k1 - k2 + k3))
        x = x + h * (k1 + 3 * k2 + 3 * k3 + k4) / 8
    return x


def likelihood_cost(x_final: np.ndarray) -> float:
    """L of the module docstring from x_T (B, 3)."""
    error2 = x_final[:, 0] ** 2 + x_final[:, 1] ** 2
    nll = error2 / (2 * SIGMA2) + math.log(2 * math.pi * SIGMA2)
    return float(np.mean(nll) + ETA * np.mean(x_final[:, 2]))


def phbench_first_loss(z0: np.ndarray) -> float:
    """The loss phbench's first optimizer step reports (torch backend, backprop)."""
    return peer_problem.phbench_stepper("torch", len(z0), adjoint=False, shards=1)(z0)


def first_batch() -> np.ndarray:
    return peer_problem.initial_batches(BATCH, 1)[0]


def test_phbench_s_first_loss_is_the_numpy_evaluation_of_the_peer_s_cost() -> None:
    z0 = first_batch()
    expected = likelihood_cost(final_state(peer_problem.initial_parameters(), z0))
    assert phbench_first_loss(z0) == pytest.approx(expected, rel=RELATIVE)


def test_phbench_s_first_loss_is_torchdyn_s() -> None:
    pytest.importorskip("torchdyn")
    z0 = first_batch()
    peer = peer_problem.torchdyn_stepper(BATCH, adjoint=False)(z0)
    assert phbench_first_loss(z0) == pytest.approx(peer, rel=RELATIVE)


def test_the_record_s_notes_carry_the_command_and_the_note() -> None:
    """Each ``--note`` becomes a line of its own after the command and the method's line."""
    arguments = ["--steps", "5", "--threads", "2", "--note", "a sweep used both cores"]
    run = start(peer_problem.parser(), arguments)
    assert (run.args.steps, run.args.threads) == (5, [2])
    lines = run.notes(peer_problem.method_note("1.0.6")).split("\n")
    assert lines[0] == (
        "- command: `python -m benchmarks.peer_problem --steps 5 --threads 2 --note "
        "'a sweep used both cores'`"
    )
    assert lines[1].startswith("- torchdyn 1.0.6; ")
    assert lines[2:] == ["- a sweep used both cores"]
    without = start(peer_problem.parser(), []).notes(peer_problem.method_note("not installed"))
    assert len(without.split("\n")) == 2
