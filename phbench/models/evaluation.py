"""Evaluation of a learned pH model against the true plant: rollouts and components.

Rollout error. From B initial states z(0) (observed coordinates, drawn from a task), the
plant and the model are rolled out unforced (u = 0) with rk4 over a uniform grid (the
model starts from its own state of z(0), ``phbench.models.losses.model_state``) and
compared in observed coordinates:

    Err(t)   = || z(t) - z_hat(t) || / || z(t) + z_hat(t) ||   (the paper's, as printed)
    Plain(t) = || z(t) - z_hat(t) || / || z(t) ||               (a plain normalised error)

with differences of periodic coordinates wrapped to (-pi, pi]. ``rollout_error_table``
has one row per t: the mean over the B rollouts and the 2.5 % and 97.5 % quantiles (the
band holding the central 95 % of the rollouts) of each.

Component errors, on a grid of q (each coordinate over the task's q box): M^-1(q), grad V(q)
(by autodiff), g(q) and D(q) of the model against the truth, in Frobenius norm, raw and
after the invariance is factored out.

The invariance. Observed as (q, qdot, qddot) (``velocity`` data) the dynamics are the
Euler-Lagrange equations M(q) qddot + C(q, qdot) qdot + grad V(q) + D(q) qdot = g(q) u, where
C is linear in M. The equation is homogeneous of degree one in (M, V, D, g), so for every
c > 0 the model (c M^-1, V / c + const, g / c, D / c) produces the same trajectories
(its momentum is p / c and its Hamiltonian H / c). The anchor V(0) = V_true(0) fixes only the
constant, not c. With ``momentum`` data, qdot = M^-1(q) p is observed directly, which
pins c = 1 on the visited states: only the offset of V remains, and the anchor removes it.
The aligned errors fit c by least squares on the grid, c = <M_hat^-1, M^-1> / <M^-1, M^-1>,
and compare M_hat^-1 / c, c g_hat, c grad V_hat and c D_hat with the truth; c is reported.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pandas as pd

from phbench.backend import time_grid
from phbench.core import PortHamiltonian
from phbench.models.losses import model_state, observed_state
from phbench.simulate import constant_input_rollout
from phbench.system import Task

COMPONENT_NAMES: tuple[str, ...] = ("mass_inv", "grad_potential", "input_matrix", "damping")
#: The columns of ``component_error_table`` besides the coordinates q1..qn.
COMPONENT_COLUMNS: tuple[str, ...] = (
    "component",
    "point",
    "true_norm",
    "raw_error",
    "aligned_error",
)


def rollouts(
    plant: PortHamiltonian,
    model: PortHamiltonian,
    z0: np.ndarray,
    horizon: float,
    dt: float,
    observation: str,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (T,), z (T, B, 2n), z_hat (T, B, 2n)): unforced rollouts in observed coordinates.

    ``z0`` is the plant's state (q, p) (B, 2n).
    """
    ts = time_grid(horizon, dt)
    backend = plant.backend
    start = backend.asarray(z0)
    zero = backend.asarray(np.zeros((z0.shape[0], plant.m)))
    truth = constant_input_rollout(plant, ts)(start, zero)
    start_obs = observed_state(plant, start, observation)
    guess = constant_input_rollout(model, ts)(model_state(model, start_obs, observation), zero)
    steps, batch, width = truth.shape
    truth_obs = observed_state(plant, truth.reshape(steps * batch, width), observation)
    guess_obs = observed_state(model, guess.reshape(steps * batch, width), observation)
    shape = (steps, batch, width)
    return (
        ts,
        backend.to_numpy(truth_obs).reshape(shape),
        backend.to_numpy(guess_obs).reshape(shape),
    )


def relative_errors(
    z: np.ndarray, z_hat: np.ndarray, periodic: tuple[bool, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """(Err, Plain) of shape (T, B) for trajectories (T, B, 2n); see the module docstring."""
    difference = z - z_hat
    for i, wrap in enumerate(periodic):
        if wrap:
            difference[..., i] = np.angle(np.exp(1j * difference[..., i]))
    distance = np.linalg.norm(difference, axis=-1)
    tiny = np.finfo(float).tiny
    err = distance / np.maximum(np.linalg.norm(z + z_hat, axis=-1), tiny)
    plain = distance / np.maximum(np.linalg.norm(z, axis=-1), tiny)
    return err, plain


def rollout_error_table(ts: np.ndarray, err: np.ndarray, plain: np.ndarray) -> pd.DataFrame:
    """One row per t: ``t``, ``err_mean``, ``err_lo``, ``err_hi``, ``plain_mean``,
    ``plain_lo``, ``plain_hi`` (lo/hi: the 2.5 % and 97.5 % quantiles over rollouts)."""
    columns: dict[str, Any] = {"t": np.asarray(ts, dtype=float)}
    for name, values in (("err", err), ("plain", plain)):
        columns[f"{name}_mean"] = values.mean(axis=1)
        columns[f"{name}_lo"] = np.quantile(values, 0.025, axis=1)
        columns[f"{name}_hi"] = np.quantile(values, 0.975, axis=1)
    return pd.DataFrame(columns)


def q_grid(task: Task, points: int) -> np.ndarray:
    """The tensor grid of ``points`` values per coordinate over the task's q extent
    (``Task.q_extent``): (points^n, n)."""
    low, high = task.q_extent()
    axes = [np.linspace(lo, hi, points) for lo, hi in zip(low, high, strict=True)]
    return np.asarray(list(itertools.product(*axes)), dtype=float)


def components(ph: PortHamiltonian, q: np.ndarray) -> dict[str, np.ndarray]:
    """M^-1 (G, n, n), grad V (G, n), g (G, n, m), D (G, n, n) and V (G,) at q (G, n)."""
    backend, xp, system = ph.backend, ph.xp, ph.system
    points = backend.asarray(q)
    grad_v = backend.grad(lambda coords: system.potential(xp, coords), points)
    values = {
        "mass_inv": system.mass_inv(xp, points),
        "grad_potential": grad_v,
        "input_matrix": system.input_matrix(xp, points),
        "damping": system.damping(xp, points),
        "potential": system.potential(xp, points),
    }
    return {key: backend.to_numpy(value).astype(float) for key, value in values.items()}


def invariance_scale(learned: dict[str, np.ndarray], truth: dict[str, np.ndarray]) -> float:
    """Least-squares c in M_hat^-1 ~ c M^-1 over the grid."""
    a, b = learned["mass_inv"], truth["mass_inv"]
    return float(np.sum(a * b) / np.sum(b * b))


def component_error_table(
    plant: PortHamiltonian, model: PortHamiltonian, q: np.ndarray
) -> tuple[pd.DataFrame, float]:
    """(table, c): one row per component per grid point, and the fitted scale c.

    Columns: ``component`` (``mass_inv``, ``grad_potential``, ``input_matrix``,
    ``damping``), ``point``, ``q1..qn``, ``true_norm``, ``raw_error`` and
    ``aligned_error`` (Frobenius norms of the truth and of the differences).
    """
    truth = components(plant, q)
    learned = components(model, q)
    c = invariance_scale(learned, truth)
    aligned = {
        "mass_inv": learned["mass_inv"] / c,
        "grad_potential": c * learned["grad_potential"],
        "input_matrix": c * learned["input_matrix"],
        "damping": c * learned["damping"],
    }
    frames = []
    for name in COMPONENT_NAMES:
        axes = tuple(range(1, truth[name].ndim))
        columns: dict[str, Any] = {"component": name, "point": np.arange(len(q))}
        for i in range(q.shape[1]):
            columns[f"q{i + 1}"] = q[:, i]
        columns["true_norm"] = np.sqrt(np.sum(truth[name] ** 2, axis=axes))
        columns["raw_error"] = np.sqrt(np.sum((learned[name] - truth[name]) ** 2, axis=axes))
        columns["aligned_error"] = np.sqrt(np.sum((aligned[name] - truth[name]) ** 2, axis=axes))
        frames.append(pd.DataFrame(columns))
    return pd.concat(frames, ignore_index=True), c


def component_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per component: relative RMS errors sqrt(mean error^2 / mean true_norm^2), raw and
    aligned (columns ``component``, ``raw_relative``, ``aligned_relative``); where the
    truth is zero everywhere (D of the planar pendulum) the absolute RMS error instead."""
    rows = []
    for name, group in table.groupby("component", sort=False):
        scale = math.sqrt(float(np.mean(group["true_norm"] ** 2))) or 1.0
        rows.append(
            {
                "component": name,
                "raw_relative": math.sqrt(float(np.mean(group["raw_error"] ** 2))) / scale,
                "aligned_relative": math.sqrt(float(np.mean(group["aligned_error"] ** 2))) / scale,
            }
        )
    return pd.DataFrame(rows)
