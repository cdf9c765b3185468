"""Rollouts of a pH system: initial states from a task, integration, trajectory tables.

Shapes: z0 (B, 2n), u (B, m), time grid ts (T,), trajectories (T, B, 2n).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from phbench.backend import Method
from phbench.core import PortHamiltonian
from phbench.programs import plant_program
from phbench.system import Task

Array = Any


def sample_initial_states(ph: PortHamiltonian, task: Task, count: int, seed: int) -> Array:
    """z0 = (q0, M(q0) qdot0) with q0_i ~ U(q_box_i), qdot0_i ~ U(qdot_box_i) per coordinate
    (``Task.q_limits``; a coordinate with low == high is that value).

    Drawn with numpy's PCG64 from ``seed``, so every backend and dtype gets the same states
    (and a box declared as one pair gives the same states as that pair per coordinate).

    Returns:
        backend array (count, 2n).
    """
    rng = np.random.default_rng(seed)
    q = rng.uniform(*task.q_limits(), size=(count, ph.n))
    qdot = rng.uniform(*task.qdot_limits(), size=(count, ph.n))
    backend = ph.backend
    return plant_program(ph, (), _state)(backend.asarray(q), backend.asarray(qdot))


def _state(plant: PortHamiltonian, q: Array, qdot: Array) -> Array:
    return plant.state(q, qdot)


def constant_input_rollout(
    ph: PortHamiltonian,
    ts: np.ndarray,
    method: Method = "rk4",
    **solver: Any,
) -> Callable[[Array, Array], Array]:
    """A compiled map (z0 (B, 2n), u (B, m)) -> z(ts) (T, B, 2n) under constant inputs u.

    On JAX the whole rollout is one ``jax.jit`` with the plant's parameter values traced
    (``phbench.programs.plant_program``): every plant of a system class, grid and solver
    shares one compile per batch size. A batch of B plants (``phbench.programs.
    plant_batch``) runs initial state b on plant b.
    """
    grid = np.asarray(ts, dtype=float)

    def rollout(plant: PortHamiltonian, z0: Array, u: Array) -> Array:
        def field(t: Array, z: Array, inputs: Array) -> Array:
            return plant.dynamics(z, inputs)

        return plant.backend.odeint(field, z0, grid, args=u, method=method, **solver)

    key = (grid.tobytes(), method, tuple(sorted(solver.items())))
    return plant_program(ph, key, rollout)


def held_input_step(ph: PortHamiltonian, dt: float, method: Method = "rk4") -> Callable[..., Array]:
    """A compiled map (z (B, 2n), u (B, m)) -> z(dt) (B, 2n): one ``method`` step of
    dz/dt = f(z, u) with u held, the model's values traced (``plant_program``): every
    plant of a class, and every learned model of an architecture, shares one compile."""

    def step(plant: PortHamiltonian, z: Array, u: Array) -> Array:
        return held_step(plant, z, u, dt, method)

    return plant_program(ph, (dt, method), step)


def held_step(ph: PortHamiltonian, z: Array, u: Array, dt: float, method: Method) -> Array:
    """z(dt) (B, 2n) from z (B, 2n) under u (B, m) held: one ``method`` step, uncompiled."""

    def field(t: Array, x: Array, inputs: Array) -> Array:
        return ph.dynamics(x, inputs)

    return ph.backend.odeint(field, z, [0.0, dt], args=u, method=method)[-1]


def energy_and_velocity(ph: PortHamiltonian) -> Callable[[Array], tuple[Array, Array]]:
    """A compiled map z (B, 2n) -> (H(z) (B,) in J, qdot = M^-1(q) p (B, n)), with the
    plant's parameter values traced as in ``constant_input_rollout``."""

    def observe(plant: PortHamiltonian, z: Array) -> tuple[Array, Array]:
        return plant.hamiltonian(z), plant.velocity(z)

    return plant_program(ph, (), observe)


def trajectory_table(
    ph: PortHamiltonian,
    ts: np.ndarray,
    traj: Array,
    u: Array,
) -> Any:
    """A tidy pandas table: one row per (trajectory, time), trajectory b on plant b when
    ``ph`` is a batch of plants (as in ``constant_input_rollout``).

    Columns: ``trajectory``, ``t`` [s], ``q1..qn`` [rad or m], ``p1..pn``, ``qdot1..qdotn``
    [rad/s or m/s] (``System.coordinate_units``), ``u1..um`` and ``H`` [J].
    """
    import pandas as pd

    steps, batch, _ = traj.shape
    flat = traj.reshape(steps * batch, 2 * ph.n) if hasattr(traj, "reshape") else traj
    backend = ph.backend
    z = backend.to_numpy(flat)
    energy, velocity = energy_and_velocity(_per_row(ph, steps))(flat)
    energy, qdot = backend.to_numpy(energy), backend.to_numpy(velocity)
    inputs = np.broadcast_to(backend.to_numpy(u)[None], (steps, batch, ph.m)).reshape(-1, ph.m)
    columns: dict[str, Any] = {
        "trajectory": np.tile(np.arange(batch), steps),
        "t": np.repeat(np.asarray(ts, dtype=float), batch),
    }
    for i in range(ph.n):
        columns[f"q{i + 1}"] = z[:, i]
    for i in range(ph.n):
        columns[f"p{i + 1}"] = z[:, ph.n + i]
    for i in range(ph.n):
        columns[f"qdot{i + 1}"] = qdot[:, i]
    for j in range(ph.m):
        columns[f"u{j + 1}"] = inputs[:, j]
    columns["H"] = energy
    table = pd.DataFrame(columns)
    return table.sort_values(["trajectory", "t"], kind="stable").reset_index(drop=True)


def _per_row(ph: PortHamiltonian, steps: int) -> PortHamiltonian:
    """The plant for the T x B rows of a flattened trajectory: one plant as it is, a batch
    of B plants (parameter values (B,)) repeated T times, as the rows (t, b) cycle b."""
    values = getattr(ph.system, "values", {})
    if all(getattr(value, "ndim", 0) == 0 for value in values.values()):
        return ph
    backend = ph.backend
    tiled = {
        key: backend.asarray(np.tile(backend.to_numpy(value), steps))
        for key, value in values.items()
    }
    return PortHamiltonian(ph.system.with_values(tiled), backend)
