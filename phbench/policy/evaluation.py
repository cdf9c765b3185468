"""Evaluation of a controller on the TRUE plant: one row per test episode.

A seeded set of test initial states (default 200, seed ``phbench.seeds.TEST_SEED``, disjoint
from the training seeds 0, 1, ...) is drawn from the task distribution ON THE PLANT and integrated
in closed loop over T_eval = 5 s (rk4, dt = 0.02 s by default) with the effort integrals
as extra state coordinates. The controller is computed from the model it was designed on
(``model``; the plant itself by default), the state evolves under the plant.

Columns of the episode table (units for torque inputs):

- ``episode``; ``q0_i``, ``qdot0_i``: the initial state (rad, rad/s);
- ``effort_u2`` = int_0^T |u|_2^2 dt (N^2 m^2 s), ``effort_l1`` = int_0^T |u|_1 dt
  (N m s), ``mean_abs_u`` = effort_l1 / (T m) (N m): three definitions of effort, as the
  paper's "control effort" is not defined exactly;
- ``terminal_error`` = |z_T - z*| (q-part wrapped in periodic coordinates; p in kg m^2/s);
- ``position_error`` = |q_T - q*| (rad, or m for lengths), ``success`` = position_error <
  ``task.success_radius`` (0.05 by default);
- ``diverged``: the closed loop blew up (a non-finite final state or effort, or
  |z_T| > 1e3): such episodes are counted (``diverged_rate``), never silently averaged in
  unnoticed;
- ``step_sensitive`` (with ``step_check``, the default): the same episode integrated again
  at dt / 2 changes a metric by more than the stated tolerance: its success or
  divergence flips, its effort_u2 or effort_l1 moves by more than ``STEP_EFFORT_TOLERANCE``
  (2 %) of its value, or its position error by more than ``STEP_ERROR_TOLERANCE`` (a tenth)
  of the task's success radius; ``success_half_step`` and ``effort_u2_half_step`` are
  that integration's. The table's metrics are those at dt. A single sensitive episode
  may be a trajectory that is itself sensitive (a pendulum passing near its upright
  state); the run's metrics depend on the integrator (a closed loop too stiff for rk4 at
  dt, e.g. a damping gain grown large) when halving dt moves its success rate by more
  than ``STEP_SUCCESS_TOLERANCE`` (1 point) or its mean effort_u2 by more than
  ``STEP_EFFORT_TOLERANCE`` (``summarize``: ``step_success_change``,
  ``step_effort_change``), and such a run says so in its message
  (``phbench.experiments.policy.step_note``). rk4 at the paper's dt = 0.02 itself moves
  the two-link swing-up's mean effort by up to 1.7 % when halved, on runs that are not
  integrator-dependent (the archived policies, benchmarks/results/archive-reevaluation-*.md),
  hence 2 %, not 1 %.

``evaluate_on_sampled_plants`` scores the same controller over many plants drawn from the
system's parameter distribution (one plant per test state, one batched call), with
``plant_NAME`` columns: its robustness to the plants it may meet.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench.backend import Method, time_grid
from phbench.controller import Controller
from phbench.core import PortHamiltonian
from phbench.nn import tree_map
from phbench.policy.costs import state_error
from phbench.programs import plant_batch
from phbench.seeds import TEST_SEED
from phbench.simulate import sample_initial_states
from phbench.system import Task

Array = Any
#: The plant draws of ``evaluate_on_sampled_plants``: fixed, like ``TEST_SEED``.
PLANTS_SEED = 2_000_029
BLOW_UP = 1e3
#: ``step_sensitive`` and a run's flag: relative change of an effort when dt is halved.
STEP_EFFORT_TOLERANCE = 2e-2
#: ``step_sensitive``: change of its position error, in units of the task's success radius.
STEP_ERROR_TOLERANCE = 0.1
#: A run's flag: change of its success rate (a share) when dt is halved.
STEP_SUCCESS_TOLERANCE = 1e-2
#: How many compiled episode rollouts ``compiled_rollout`` keeps (oldest dropped first).
ROLLOUT_CACHE = 8
_rollouts: dict[tuple[Any, ...], tuple[tuple[Any, ...], Any]] = {}


def compiled_rollout(
    controller: Controller,
    plant: PortHamiltonian,
    design: PortHamiltonian,
    task: Task,
    horizon: float,
    dt: float,
    method: Method,
) -> Any:
    """The backend-compiled map (x0 (B, 2n + 2), params) -> final (B, 2n + 2) of the closed
    loop with the effort integrals int |u|^2 dt, int |u|_1 dt as the last two coordinates.

    Kept for the same objects and settings, so that scoring new parameters of one
    controller (checkpoints during training) reuses one compiled program instead of
    tracing and compiling the 250-step rollout again each time.
    """
    objects = (controller, plant, design, task)
    key = (*(id(item) for item in objects), horizon, dt, method)
    if key in _rollouts:
        return _rollouts[key][1]
    backend, xp, n = plant.backend, plant.xp, plant.n
    ts = time_grid(horizon, dt)

    def closed_loop(t: Array, x: Array, args: Any) -> Array:
        z = x[:, : 2 * n]
        u = controller.control(t, z, args, design, task)
        efforts = xp.stack([xp.sum(u**2, axis=-1), xp.sum(xp.abs(u), axis=-1)], axis=-1)
        return xp.concat([plant.dynamics(z, u), efforts], axis=-1)

    def rollout(x0: Array, args: Any) -> Array:
        return backend.odeint(closed_loop, x0, ts, args=args, method=method)[-1]

    compiled = backend.jit(rollout)
    if len(_rollouts) >= ROLLOUT_CACHE:
        _rollouts.pop(next(iter(_rollouts)))
    _rollouts[key] = (objects, compiled)  # the objects pin their ids while cached
    return compiled


def final_states(
    controller: Controller,
    params: Any,
    plant: PortHamiltonian,
    design: PortHamiltonian,
    task: Task,
    z0: Array,
    horizon: float,
    dt: float,
    method: Method,
) -> tuple[np.ndarray, np.ndarray]:
    """(z_T (B, 2n), effort integrals (B, 2): int |u|^2 dt, int |u|_1 dt) of the closed loop
    from z0 (B, 2n), as backend arrays."""
    backend, xp = plant.backend, plant.xp
    rollout = compiled_rollout(controller, plant, design, task, horizon, dt, method)
    x0 = xp.concat([z0, xp.zeros_like(z0[:, :2])], axis=-1)
    final = rollout(x0, tree_map(backend.asarray, params))
    return final[:, : 2 * plant.n], final[:, 2 * plant.n :]


def episode_metrics(
    plant: PortHamiltonian, task: Task, final: Array, efforts: Array, horizon: float
) -> dict[str, np.ndarray]:
    """The metric columns (numpy) of episodes ending at ``final`` (B, 2n) with effort
    integrals ``efforts`` (B, 2), backend arrays (see the module)."""
    backend, n = plant.backend, plant.n
    error = backend.to_numpy(state_error(plant, final, task))
    z_final, integrals = backend.to_numpy(final), backend.to_numpy(efforts)
    position_error = np.linalg.norm(error[:, :n], axis=-1)
    finite = np.isfinite(z_final).all(axis=-1) & np.isfinite(integrals).all(axis=-1)
    with np.errstate(invalid="ignore", over="ignore"):
        diverged = ~finite | (np.linalg.norm(np.nan_to_num(z_final), axis=-1) > BLOW_UP)
    return {
        "effort_u2": integrals[:, 0],
        "effort_l1": integrals[:, 1],
        "mean_abs_u": integrals[:, 1] / (horizon * plant.m),
        "terminal_error": np.linalg.norm(error, axis=-1),
        "position_error": position_error,
        "success": (position_error < task.success_radius) & ~diverged,
        "diverged": diverged,
    }


def step_sensitive(
    coarse: dict[str, np.ndarray], fine: dict[str, np.ndarray], task: Task
) -> np.ndarray:
    """Per episode, whether the metrics at dt (``coarse``) and dt / 2 (``fine``) differ by
    more than the tolerances of the module (a non-finite metric on one side only counts
    as a difference)."""
    flips = (coarse["success"] != fine["success"]) | (coarse["diverged"] != fine["diverged"])
    with np.errstate(invalid="ignore", over="ignore"):
        moved = np.zeros_like(flips)
        for key in ("effort_u2", "effort_l1"):
            scale = np.maximum(np.abs(fine[key]), np.finfo(float).tiny)
            moved |= ~(np.abs(coarse[key] - fine[key]) <= STEP_EFFORT_TOLERANCE * scale)
        radius = STEP_ERROR_TOLERANCE * task.success_radius
        moved |= ~(np.abs(coarse["position_error"] - fine["position_error"]) <= radius)
    both_diverged = coarse["diverged"] & fine["diverged"]
    return flips | (moved & ~both_diverged)


def evaluate_controller(
    controller: Controller,
    params: Any,
    plant: PortHamiltonian,
    task: Task,
    *,
    model: PortHamiltonian | None = None,
    count: int = 200,
    seed: int = TEST_SEED,
    horizon: float = 5.0,
    dt: float = 0.02,
    method: Method = "rk4",
    step_check: bool = True,
) -> Any:
    """The episode table (pandas) of ``controller`` with numpy ``params`` on ``plant``;
    with ``step_check``, also integrated at dt / 2 for the ``step_sensitive`` column."""
    import pandas as pd

    design = model if model is not None else plant
    backend = plant.backend
    z0 = sample_initial_states(plant, task, count, seed)
    settings = (controller, params, plant, design, task, z0, horizon)
    z_final, integrals = final_states(*settings, dt, method)
    metrics = episode_metrics(plant, task, z_final, integrals, horizon)
    start = backend.to_numpy(z0)
    qdot0 = backend.to_numpy(plant.velocity(z0))
    columns: dict[str, Any] = {"episode": np.arange(count)}
    for i in range(plant.n):
        columns[f"q0_{i + 1}"] = start[:, i]
    for i in range(plant.n):
        columns[f"qdot0_{i + 1}"] = qdot0[:, i]
    columns |= metrics
    if step_check:
        fine = episode_metrics(plant, task, *final_states(*settings, dt / 2, method), horizon)
        columns["step_sensitive"] = step_sensitive(metrics, fine, task)
        columns["success_half_step"] = fine["success"]
        columns["effort_u2_half_step"] = fine["effort_u2"]
    return pd.DataFrame(columns)


def evaluate_on_sampled_plants(
    controller: Controller,
    params: Any,
    plant: PortHamiltonian,
    task: Task,
    *,
    model: PortHamiltonian | None = None,
    count: int = 1000,
    horizon: float = 5.0,
    dt: float = 0.02,
    method: Method = "rk4",
) -> Any:
    """The episode table of ``controller`` over ``count`` plants drawn around ``plant``
    (``System.sample_plant``: every parameter with a distribution from U(low, high), seed
    ``PLANTS_SEED``), test state k on plant k, all in one batched call
    (``phbench.programs.plant_batch``).

    The controller computes u from ``model``, the design model it was trained on (default:
    ``plant`` itself, the nominal plant): this is how robust it is to the plants it may
    meet. The draws and the test states (``TEST_SEED``) are fixed, so every controller and
    training seed meets the same plants from the same states. Columns: those of
    ``evaluate_controller`` plus ``plant_NAME`` per parameter.
    """
    rng = np.random.default_rng(PLANTS_SEED)
    draws = [plant.system.sample_plant(rng) for _ in range(count)]
    backend = plant.backend
    plants = PortHamiltonian(plant_batch(plant.system, draws, backend), backend)
    episodes = evaluate_controller(
        controller,
        params,
        plants,
        task,
        model=model if model is not None else plant,
        count=count,
        horizon=horizon,
        dt=dt,
        method=method,
    )
    for key, value in plants.system.values.items():
        episodes[f"plant_{key}"] = backend.to_numpy(value)
    return episodes


def step_dependent(summary: dict[str, float]) -> bool:
    """Whether a run's metrics (``summarize``) depend on the evaluation step: halving it
    moved the success rate or the mean effort_u2 by more than the tolerances."""
    return (
        summary.get("step_success_change", 0.0) > STEP_SUCCESS_TOLERANCE
        or summary.get("step_effort_change", 0.0) > STEP_EFFORT_TOLERANCE
    )


def relative_change(value: float, reference: float) -> float:
    """|value - reference| / |reference|: 0 for equal finite values (no effort at either
    step), inf where it is not finite (a zero or non-finite reference, a non-finite value)."""
    if value == reference and np.isfinite(value):
        return 0.0
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        change = float(np.abs(np.float64(value) - reference) / np.abs(np.float64(reference)))
    return change if np.isfinite(change) else np.inf


def summarize(episodes: Any) -> dict[str, float]:
    """Means of the effort and error columns, median terminal error, success and
    divergence rates; where the step was checked, the share of step-sensitive episodes
    and the change of the success rate (absolute) and of the mean effort_u2 (relative)
    when the step is halved (non-finite: inf)."""
    checked = {}
    if "step_sensitive" in episodes:
        checked = {
            "step_sensitive_rate": float(episodes["step_sensitive"].mean()),
            "step_success_change": abs(
                float(episodes["success"].mean()) - float(episodes["success_half_step"].mean())
            ),
            "step_effort_change": relative_change(
                float(episodes["effort_u2"].mean()), float(episodes["effort_u2_half_step"].mean())
            ),
        }
    return {
        "effort_u2": float(episodes["effort_u2"].mean()),
        "effort_l1": float(episodes["effort_l1"].mean()),
        "mean_abs_u": float(episodes["mean_abs_u"].mean()),
        "terminal_error": float(episodes["terminal_error"].mean()),
        "terminal_error_median": float(episodes["terminal_error"].median()),
        "position_error": float(episodes["position_error"].mean()),
        "success_rate": float(episodes["success"].mean()),
        "diverged_rate": float(episodes["diverged"].mean()),
    } | checked


def closed_loop_states(
    controller: Controller,
    params: Any,
    plant: PortHamiltonian,
    design: PortHamiltonian,
    task: Task,
    z0: Array,
    ts: np.ndarray,
) -> np.ndarray:
    """States (T, B, 2n) of ``plant`` at times ts from z0 (B, 2n) under the controller with
    numpy ``params`` computed on ``design`` (one rk4 step per interval of ts)."""
    backend = plant.backend

    def field(t: Array, z: Array, args: Any) -> Array:
        return plant.dynamics(z, controller.control(t, z, args, design, task))

    def rollout(start: Array, args: Any) -> Array:
        return backend.odeint(field, start, ts, args=args)

    with backend.no_graph():
        states = backend.jit(rollout)(z0, tree_map(backend.asarray, params))
    return backend.to_numpy(states)
