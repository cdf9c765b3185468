"""The steps of co-learning (paper Section 3, Fig. 1): data, model binding, joint step.

Data of the theta-step. The step-excited pool (Phase 0, ``step_excitation``: trajectories
of ``step_horizon`` s under constant inputs) is fixed; after each phi-step the TRUE plant
is rolled out under the current policy (``collect``) and the policy-excited trajectories
are cut into consecutive, non-overlapping windows of the step trajectories' length L
samples, which accumulate in a policy-excited pool. The theta-step data is every window of
that pool (P of them) plus S = min(round(P (1 - mix) / mix), all) step trajectories drawn
without replacement, so a fraction ``mix`` of the trajectories is policy-excited (mix = 0:
step data only; mix = 1: policy data only).

theta-step: ``phbench.models.training.fit`` warm-started from the current parameters,
policy frozen. phi-step: ``phbench.policy.known_plant.phi_step`` warm-started on the
updated model, the learned model at theta bound to the backend (``bind``), model frozen; passive
controllers get the dissipation regularizer of ``PolicySettings.cost``.

Joint (the naive end-to-end ablation): one optimizer over (theta, phi) minimising

    L(theta, phi) = mean_batch || zdot - f_theta(z, u) ||^2 + L_u(phi; f_theta)

per step, a minibatch of derivative examples of the theta-step data with a batch of
initial states; the policy gradient reaches theta through the model rollout.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench.backend import Backend
from phbench.controller import Controller, split_constants
from phbench.core import Bound
from phbench.core import bind as bind_system
from phbench.errors import PhbenchError
from phbench.learned_model import LearnedModel
from phbench.models.data import Dataset
from phbench.models.losses import derivative_loss
from phbench.models.training import TrainSettings, examples, minibatches
from phbench.nn import tree_map
from phbench.policy.known_plant import iteration_settings
from phbench.policy.training import PolicyObjective, PolicySettings
from phbench.system import Task


def bind(model: LearnedModel, params: Any, backend: Backend) -> Bound:
    """The model with numpy ``params`` bound to ``backend`` (frozen), by its structure."""
    return bind_system(model.with_params(tree_map(backend.asarray, params)), backend)


def windows(data: Dataset, length: int) -> Dataset:
    """Consecutive non-overlapping windows of ``length`` samples: (N floor(T / L), L, .)."""
    count, steps, _ = data.z.shape
    per = steps // length
    if per < 1:
        raise PhbenchError(f"trajectories of {steps} samples are shorter than {length}")

    def cut(array: np.ndarray) -> np.ndarray:
        return array[:, : per * length].reshape(count * per, length, array.shape[-1])

    return Dataset(data.t[:length], cut(data.z), cut(data.zdot), cut(data.u), data.observation)


def bounded_windows(data: Dataset, bound: float) -> tuple[Dataset, int]:
    """The windows of ``data`` whose states, rates and inputs are finite and whose states
    stay within ``bound`` (|z|_inf, the evaluation's blow-up size), and how many were left
    out. A policy designed on a poor model can blow the true plant up; its samples would
    make the next fit's loss overflow (a NaN loss at the first step) instead of teaching
    the model anything."""
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.isfinite(data.z).all(axis=(1, 2)) & np.isfinite(data.zdot).all(axis=(1, 2))
        finite &= np.isfinite(data.u).all(axis=(1, 2))
        kept = finite & (np.abs(np.nan_to_num(data.z)).max(axis=(1, 2)) < bound)
    return data.subset(np.flatnonzero(kept)), int((~kept).sum())


def concatenate(parts: list[Dataset]) -> Dataset:
    """The trajectories of datasets with the same time grid, in order."""
    first = parts[0]
    return Dataset(
        first.t,
        np.concatenate([part.z for part in parts]),
        np.concatenate([part.zdot for part in parts]),
        np.concatenate([part.u for part in parts]),
        first.observation,
    )


def mixture(step: Dataset, policy: Dataset | None, mix: float, seed: int) -> Dataset:
    """All policy windows plus the step trajectories that make them a fraction ``mix``."""
    if policy is None or len(policy) == 0 or mix == 0:
        return step
    if mix == 1:
        return policy
    wanted = min(len(step), round(len(policy) * (1 - mix) / mix))
    chosen = np.sort(np.random.default_rng(seed).choice(len(step), wanted, replace=False))
    return concatenate([step.subset(chosen), policy]) if wanted else policy


def joint_step(
    model: LearnedModel,
    controller: Controller,
    task: Task,
    backend: Backend,
    data: Dataset,
    params: dict[str, Any],
    settings: PolicySettings,
    model_batch: int,
    iteration: int,
) -> tuple[dict[str, Any], list[float]]:
    """``settings.iters`` steps of the joint loss on {"model": theta, "policy": phi}.

    Returns the numpy parameters and the joint loss before each step.
    """
    z, zdot, u = examples(data, TrainSettings(loss="derivative"))
    shifted = iteration_settings(settings, iteration)
    states = PolicyObjective(controller, bind(model, params["model"], backend), task, shifted)
    policy, constants = split_constants(controller, params["policy"])
    fixed = tree_map(backend.asarray, constants)

    def loss(tree: dict[str, Any], z: Any, zdot: Any, u: Any, z0: Any) -> Any:
        ph = bind_system(model.with_params(tree["model"]), backend)
        fidelity = backend.xp.mean(derivative_loss(ph, z, zdot, u, data.observation))
        objective = PolicyObjective(controller, ph, task, shifted)
        return fidelity + objective.loss({**tree["policy"], **fixed}, z0)

    trainable = {"model": params["model"], "policy": policy}
    optimizer = backend.optimizer(loss, backend.parameters(trainable), settings.optimizer)
    batch = min(model_batch, z.shape[0])
    rng = np.random.default_rng(shifted.seed)
    losses: list[float] = []
    while len(losses) < settings.iters:
        for index in minibatches(z.shape[0], batch, rng):
            if len(losses) == settings.iters:
                break
            arrays = (backend.asarray(a[index]) for a in (z, zdot, u))
            value = optimizer.step(*arrays, states.initial_states(len(losses)))
            if not np.isfinite(value):
                raise PhbenchError(f"joint loss became {value} at step {len(losses)}")
            losses.append(value)
    trained = backend.parameters_to_numpy(optimizer.params)
    return {"model": trained["model"], "policy": {**trained["policy"], **constants}}, losses
