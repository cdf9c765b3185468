"""The helpers that controller laws and networks share (re-exported by ``phbench``).

Shapes: t a scalar (s), q and p (B, n), z (B, 2n) = (q, p), u (B, m); ``xp`` is the
backend's array namespace and ``ph`` a model bound to a backend (``phbench.core``).

- normalisation constants of the networks: ``input_scales`` (``SCALE_SAMPLES`` states of
  the task drawn on the model, seed ``SCALE_SEED``) and ``constants_on``, a parameter
  tree's constants computed again on another model;
- network inputs: ``configuration_features``, ``state_features`` (and their widths),
  ``held_time``;
- errors and linear algebra: ``periodic_flags``, ``wrap_error``, ``target_error``,
  ``matvec``, ``diagonal_matrices``, ``left_pseudo_inverse_apply``, ``potential_gradient``;
- the gain controllers' law: ``gain_params``, ``quadratic_shaped_energy`` and its rate
  ``quadratic_shaped_energy_rate`` (``phbench.gain_controller``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench.controller import Controller, ControllerSettings, split_constants
from phbench.core import PortHamiltonian
from phbench.simulate import sample_initial_states
from phbench.system import Task

Array = Any
#: How many initial states ``input_scales`` draws, and from which seed.
SCALE_SAMPLES = 1024
SCALE_SEED = 0


def constants_on(controller: Controller, params: Any, ph: PortHamiltonian, task: Task) -> Any:
    """``params`` with its fixed constants (``Controller.constants``) computed again on the
    model ``ph``, the trained parameters unchanged: the constants ``init_params`` sets on
    ``ph`` (deterministic: ``input_scales`` draws from ``SCALE_SEED``). The co-learning
    loop calls it after every model update, so that a controller's units follow the
    current model instead of the warm-up one (a near-singular warm-up M^-1 once gave a
    momentum scale 70x too large for the whole run)."""
    if not controller.constants:
        return params
    fresh = controller.init_params(np.random.default_rng(SCALE_SEED), ph, task)
    trained, _ = split_constants(controller, params)
    _, constants = split_constants(controller, fresh)
    return {**trained, **constants}


def input_scales(ph: PortHamiltonian, task: Task) -> dict[str, np.ndarray]:
    """Normalisation constants of the controller networks, from ``SCALE_SAMPLES`` initial
    states z0 of the task drawn on the model ``ph`` (seed ``SCALE_SEED``):

    - ``q`` (n,): standard deviation of q_i (rad); a non-periodic q_i enters a network as
      q_i / s_q,i (periodic ones as cos q_i, sin q_i);
    - ``p`` (n,): standard deviation of p_i; p enters as p / s_p;
    - ``energy`` (): max H - min H over the samples (J), the unit of an added potential
      (only for a model with an energy);
    - ``torque`` (m,): standard deviation of (g^+ dH/dq)_i (the model's input units, N m
      for torques), the unit of a policy network's output. A model with only a vector
      field has no g or H: there the torque is the input that cancels the momentum rate
      of the unforced model, B^+ (-f_p(z, 0)) with B = [f_p(z, e_j) - f_p(z, 0)]_j (the
      input matrix of a control-affine model; for a pH model it would give g^+ (dH/dq +
      D dH/dp)).

    Zero spreads (a coordinate that the task never varies) are replaced by 1.
    """
    backend = ph.backend
    z0 = sample_initial_states(ph, task, SCALE_SAMPLES, SCALE_SEED)
    q, p = ph.split(z0)
    scales = {"q": backend.to_numpy(q).std(axis=0), "p": backend.to_numpy(p).std(axis=0)}
    if ph.structure == "vector_field":
        torque = backend.to_numpy(_drift_cancelling_input(ph, z0))
    else:
        energy = backend.to_numpy(ph.hamiltonian(z0))
        dh_dq = ph.split(ph.grad_hamiltonian(z0))[0]
        g = ph.system.input_matrix(ph.xp, q)
        torque = backend.to_numpy(left_pseudo_inverse_apply(ph.xp, g, dh_dq))
        scales["energy"] = np.asarray(energy.max() - energy.min())
    scales["torque"] = torque.std(axis=0)
    return {key: np.where(value > 0, value, 1.0) for key, value in scales.items()}


def _drift_cancelling_input(ph: Any, z: Array) -> Array:
    """B^+ (-f_p(z, 0)) (B, m) of a vector-field model (see ``input_scales``)."""
    xp, n, m = ph.xp, ph.n, ph.m
    zero = xp.zeros_like(z[:, :1]) * ph.backend.asarray(np.zeros((1, m)))  # on z's device
    drift = ph.dynamics(z, zero)[:, n:]
    eye = ph.backend.asarray(np.eye(m))
    columns = [ph.dynamics(z, zero + eye[j][None, :])[:, n:] - drift for j in range(m)]
    return left_pseudo_inverse_apply(xp, xp.stack(columns, axis=-1), -drift)


def periodic_flags(ph: PortHamiltonian) -> tuple[bool, ...]:
    """Per coordinate, whether the model is 2 pi-periodic in q_i (``system.periodic``;
    a model that does not declare it is treated as non-periodic)."""
    return tuple(getattr(ph.system, "periodic", (False,) * ph.n))


def wrap_error(xp: Any, error: Array, periodic: tuple[bool, ...]) -> Array:
    """Wrap the periodic columns of an error (B, k) to (-pi, pi]; others unchanged.

    ``periodic`` may be shorter than k (the q-part of a state error): later columns
    are never wrapped.
    """
    columns = [
        xp.atan2(xp.sin(error[:, i]), xp.cos(error[:, i]))
        if i < len(periodic) and periodic[i]
        else error[:, i]
        for i in range(error.shape[1])
    ]
    return xp.stack(columns, axis=-1)


def configuration_features(xp: Any, q: Array, periodic: tuple[bool, ...], q_scale: Array) -> Array:
    """Network inputs from q (B, n): (cos q_i, sin q_i) for periodic q_i, else q_i / s_q,i
    (``q_scale`` (n,), from ``input_scales``)."""
    columns = []
    for i, flag in enumerate(periodic):
        columns += [xp.cos(q[:, i]), xp.sin(q[:, i])] if flag else [q[:, i] / q_scale[i]]
    return xp.stack(columns, axis=-1)


def configuration_width(periodic: tuple[bool, ...]) -> int:
    """Width of ``configuration_features``: n plus one per periodic coordinate."""
    return len(periodic) + sum(periodic)


def state_features(
    xp: Any, t: Array | None, z: Array, periodic: tuple[bool, ...], scales: Any
) -> Array:
    """Network inputs from (t, z): configuration features of q, then p / s_p, then t (s)
    if given (``scales`` from ``input_scales``).

    With no periodic coordinate this is the paper's (2n + 1)-dimensional (q, p, t).
    """
    n = len(periodic)
    parts = [configuration_features(xp, z[:, :n], periodic, scales["q"]), z[:, n:] / scales["p"]]
    if t is not None:
        parts.append(t * xp.ones_like(z[:, :1]))
    return xp.concat(parts, axis=-1)


def held_time(xp: Any, t: Array, z: Array, horizon: float | None) -> Array:
    """The time input (B, 1) of a law trained on [0, T]: min(t, T) for every row of z
    (B, 2n); t itself when ``horizon`` T is None. Beyond T the input is constant, so the
    law's gradient in t is zero there."""
    times = t * xp.ones_like(z[:, :1])
    if horizon is None:
        return times
    return xp.where(times > horizon, xp.full_like(times, horizon), times)


def state_width(periodic: tuple[bool, ...], with_time: bool) -> int:
    """Width of ``state_features``."""
    return configuration_width(periodic) + len(periodic) + int(with_time)


def target_error(xp: Any, ph: PortHamiltonian, q: Array, task: Task) -> Array:
    """q - q* (B, n), wrapped to (-pi, pi] in the periodic coordinates."""
    target = ph.backend.asarray(np.asarray(task.target_q, dtype=float))
    return wrap_error(xp, q - target, periodic_flags(ph))


def matvec(matrix: Array, vector: Array) -> Array:
    """Batched A x: (B, r, c) @ (B, c) -> (B, r)."""
    return (matrix @ vector[:, :, None])[:, :, 0]


def diagonal_matrices(xp: Any, diagonals: Array) -> Array:
    """Batched diag: (B, k) -> (B, k, k), on the device of ``diagonals`` (a traced JAX
    value has none: its constants follow the computation)."""
    device = getattr(diagonals, "device", None)
    eye = xp.eye(diagonals.shape[-1], dtype=diagonals.dtype, device=device)
    return diagonals[:, :, None] * eye


def left_pseudo_inverse_apply(xp: Any, matrix: Array, vector: Array) -> Array:
    """A^+ x = (A^T A)^-1 A^T x for full-column-rank A (B, r, c) and x (B, r): (B, c).

    With one column (c = 1, a single input channel) A^T A is a scalar per row and the solve
    is a division; a batched 1 x 1 ``solve`` costs an LU factorisation and two triangular
    solves per call (6.6 % of a compiled oes policy step's kernel time,
    ``benchmarks/diagnostics/kernel_profile.py``).
    """
    transpose = xp.matrix_transpose(matrix)
    gram, projected = transpose @ matrix, matvec(transpose, vector)
    if matrix.shape[-1] == 1:
        return projected / gram[:, :, 0]
    return xp.linalg.solve(gram, projected[:, :, None])[:, :, 0]


def gain_params(settings: ControllerSettings, proportional: int, derivative: int) -> Any:
    """Log-gains of a gain controller: kp = exp(log_kp) > 0 (k entries), kd likewise."""
    return {
        "log_kp": np.full(proportional, np.log(settings.kp)),
        "log_kd": np.full(derivative, np.log(settings.kd)),
    }


def quadratic_shaped_energy(z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
    """H_d = 1/2 p^T M^-1 p + 1/2 (q - q*)^T Kp (q - q*), shape (B,), in J.

    The desired energy of the gain controllers: the natural potential cancelled and
    replaced by a quadratic one with diagonal Kp = diag(exp(log_kp)) at q*.
    """
    q, _ = ph.split(z)
    error = target_error(ph.xp, ph, q, task)
    spring = 0.5 * ph.xp.sum(ph.xp.exp(params["log_kp"]) * error**2, axis=-1)
    return ph.kinetic_energy(z) + spring


def quadratic_shaped_energy_rate(
    u: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
) -> Array:
    """dH_d/dt of ``quadratic_shaped_energy`` along f(z, u), shape (B,), in W.

    Without autodiff of H_d: H_d = H + 1/2 e^T Kp e - V, the power balance gives
    dH/dt = u^T y - dH/dp^T D dH/dp, and d(1/2 e^T Kp e - V)/dt = (Kp e - dV/dq) . dH/dp
    with dH/dp = qdot = M^-1 p (e = q - q* wrapped: de/dq = I).
    """
    xp = ph.xp
    q, p = ph.split(z)
    mass_inv = ph.system.mass_inv(xp, q)
    dh_dp = 0.5 * ((mass_inv + xp.matrix_transpose(mass_inv)) @ p[:, :, None])[:, :, 0]
    g = ph.system.input_matrix(xp, q)
    output = (xp.matrix_transpose(g) @ dh_dp[:, :, None])[:, :, 0]
    damping = ph.system.damping(xp, q)
    dissipation = xp.sum(dh_dp * (damping @ dh_dp[:, :, None])[:, :, 0], axis=-1)
    shaped = xp.exp(params["log_kp"]) * target_error(xp, ph, q, task) - potential_gradient(ph, q)
    return xp.sum(u * output, axis=-1) - dissipation + xp.sum(shaped * dh_dp, axis=-1)


def potential_gradient(ph: PortHamiltonian, q: Array) -> Array:
    """dV/dq of the model's potential, shape (B, n)."""
    return ph.backend.grad(lambda x: ph.system.potential(ph.xp, x), q)
