"""Policy optimization by backpropagation through rollouts of a pH model (paper Section 3,
phi-step; Section 5 training details).

Each iteration draws a batch of B initial states from the task distribution
(``sample_initial_states``, stream ``policy_batch`` of ``seed``, index ``iteration``
(``phbench.seeds``); the batch shape never changes, so
JAX compiles the training step once), integrates the closed loop of the MODEL ``ph``
(true, perturbed or learned) with ``backend.odeint`` over [0, T] on the grid of step dt,
with the effort integral as an extra state coordinate,

    d/dt (z, c) = (f(z, u(t, z)), r(u(t, z))),   r = |u|_1 (regulation) or |u|^2 (swing-up),

and takes one optimizer step on

    L_u = mean_i L(z_T^i) + eta mean_i c_T^i + L_diss     (``phbench.policy.costs``).

With ``randomize`` (domain randomisation) each state of a step runs on its own plant
drawn around the model (``step_batch``), while u is still computed from the model.

A step whose loss or gradient is not finite changes nothing and is recorded as skipped
(``Optimizer.skipped``); ``MAX_SKIPPED_IN_A_ROW`` skipped steps in a row stop the run
(``PolicyDivergedError``).
With ``randomize`` or ``drop_nonfinite`` the optimizer first takes such a step again
without the states whose own loss or gradient is not finite (``drop_rows`` of
``phbench.Optimizer``, counted per step in ``TrainingResult.dropped``). A drawn plant too
fast for the fixed step (m l^2 -> 0 on the planar pendulum) has a finite rollout whose
gradient through the rk4 steps overflows; a learned model whose M^-1 sits at its floor
eps far from its data turns qdot0 into a momentum p0 = M(q0) qdot0 of order qdot0 / eps,
and its rollout leaves float range. Either would otherwise make every step of its batch
useless.

Gradients are by direct backpropagation through the rk4 steps (default) or by the
continuous adjoint (``adjoint=True``). Backpropagation on torch keeps what every step of
the rollout computed (memory ~ steps x B x the field's work); with ``checkpoint_steps = S``
it keeps one segment of S steps at a time and runs each segment again in the backward pass
(``Backend.odeint``; one more forward pass, the same gradients), for a backend that
``supports_checkpoint_steps``.
Defaults of ``PolicySettings``: rk4, dt = 0.02 s, T = 3 s, B = 512, Adam, lr 1e-3, weight
decay 1e-4 (the paper's). Sweeps and the CLI build their settings with
``phbench.experiments.policy.PolicyOptions``, whose defaults for network controllers are
lr 3e-3 cosine-annealed to lr / 100 and the gradient norm clipped to 100
(docs/controllers.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from phbench.backend import Backend, Method, time_grid
from phbench.controller import Controller, split_constants
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.nn import flatten_tree, tree_map
from phbench.optim import OptimizerSettings
from phbench.policy.costs import (
    CostSettings,
    dissipation_excess,
    running_cost,
    state_error,
    terminal_cost,
)
from phbench.programs import plant_batch
from phbench.progress import report_step
from phbench.seeds import stream
from phbench.simulate import sample_initial_states
from phbench.system import System, Task

Array = Any

#: consecutive optimizer steps with a non-finite loss or gradient after which training stops
MAX_SKIPPED_IN_A_ROW = 10


class PolicyDivergedError(PhbenchError):
    """``MAX_SKIPPED_IN_A_ROW`` optimizer steps in a row had a non-finite loss or gradient
    (with ``drop_nonfinite``: not one state of their batch kept a finite one)."""


@dataclass(frozen=True)
class PolicySettings:
    """Attributes:
    horizon: training horizon T (s).
    dt: rk4 step and output interval (s).
    batch: initial states per iteration.
    iters: optimizer steps.
    method: ``rk4`` (default) or ``dopri5``.
    rtol, atol: dopri5's relative and absolute tolerances.
    adjoint: gradients by the continuous adjoint instead of backpropagation.
    checkpoint_steps: rk4 steps per segment of a training rollout that backpropagation
        recomputes instead of storing (rk4 without the adjoint); None: store every step.
    seed: seed of the batches of initial states (step k: ``stream(seed, "policy_batch", k)``).
    optimizer: Adam/RAdam settings.
    cost: the task cost and regularizer.
    checkpoints: every this many steps (and before the first and after the last), the
        parameters go to ``train_policy``'s ``checkpoint`` callback; 0: never.
    randomize: domain randomisation: each training state of a step runs on its own plant
        drawn around the model (``System.sample_plant``, stream ``policy_plants`` of
        ``seed``, index: step), while the controller still computes u from the model.
        Needs a model that is a ``phbench.System``. Implies ``drop_nonfinite``.
    drop_nonfinite: a step whose loss or gradient is not finite is taken again without the
        states whose own loss or gradient is not finite (``drop_rows`` of
        ``phbench.Optimizer``); the co-learning loop sets it, since a learned model can
        leave float range from states far from its data.
    """

    horizon: float = 3.0
    dt: float = 0.02
    batch: int = 512
    iters: int = 500
    method: Method = "rk4"
    rtol: float = 1e-7
    atol: float = 1e-9
    adjoint: bool = False
    checkpoint_steps: int | None = None
    seed: int = 0
    optimizer: OptimizerSettings = field(
        default_factory=lambda: OptimizerSettings(name="adam", lr=1e-3, weight_decay=1e-4)
    )
    cost: CostSettings = field(default_factory=CostSettings)
    checkpoints: int = 0
    randomize: bool = False
    drop_nonfinite: bool = False

    def __post_init__(self) -> None:
        if self.batch < 1 or self.iters < 0:
            raise PhbenchError(f"batch must be >= 1 and iters >= 0, got {self.batch}, {self.iters}")
        if self.checkpoints < 0:
            raise PhbenchError(f"checkpoints must be >= 0, got {self.checkpoints}")
        Backend.check_checkpoint_steps(self.checkpoint_steps, self.method, self.adjoint)
        time_grid(self.horizon, self.dt)

    def is_checkpoint(self, step: int) -> bool:
        """Whether the parameters after ``step`` optimizer steps are a checkpoint."""
        if not self.checkpoints:
            return False
        return step % self.checkpoints == 0 or step == self.iters


class PolicyObjective:
    """The policy cost L_u(params, z0) of a controller on a model, for one task.

    Arguments:
        controller: the controller whose parameters are optimized.
        ph: the model the rollouts integrate (its backend does the autodiff).
        task: target and initial-state distribution.
        settings: horizon, grid, solver and cost; ``checkpoint_steps`` needs a backend that
            ``supports_checkpoint_steps``.
    """

    def __init__(
        self, controller: Controller, ph: PortHamiltonian, task: Task, settings: PolicySettings
    ) -> None:
        if settings.checkpoint_steps is not None and not ph.backend.supports_checkpoint_steps:
            raise PhbenchError(
                f"backend {ph.backend.name!r} does not support checkpoint_steps; leave it unset"
            )
        self.controller = controller
        self.ph = ph
        self.task = task
        self.settings = settings
        self.ts = time_grid(settings.horizon, settings.dt)
        self.regularize = settings.cost.dissipation and controller.passive

    def closed_loop(
        self, t: Array, x: Array, params: Any, plant: PortHamiltonian | None = None
    ) -> Array:
        """The augmented field d/dt (z, c), shape (B, 2n + 1): u from the model, z moving
        under ``plant`` (default: the model)."""
        ph, xp = self.ph, self.ph.xp
        z = x[:, : 2 * ph.n]
        u = self.controller.control(t, z, params, ph, self.task)
        effort = running_cost(xp, self.task, u)
        moving = plant if plant is not None else ph
        return xp.concat([moving.dynamics(z, u), effort[:, None]], axis=-1)

    def rollout(self, params: Any, z0: Array, plant: PortHamiltonian | None = None) -> Array:
        """(z, c) at every time of the grid, shape (T, B, 2n + 1), with c(0) = 0, on
        ``plant`` (default: the model)."""
        xp = self.ph.xp
        x0 = xp.concat([z0, xp.zeros_like(z0[:, :1])], axis=-1)
        solver = self.settings
        # passed only when set: a backend without the trait need not know the keyword
        segments = {"checkpoint_steps": solver.checkpoint_steps} if solver.checkpoint_steps else {}

        def field(t: Array, x: Array, args: Any) -> Array:
            return self.closed_loop(t, x, args, plant)

        return self.ph.backend.odeint(
            field,
            x0,
            self.ts,
            args=params,
            method=solver.method,
            rtol=solver.rtol,
            atol=solver.atol,
            adjoint=solver.adjoint,
            **segments,
        )

    def _terms(
        self, params: Any, z0: Array, plants: Any = None
    ) -> tuple[Array, Array, Array | None]:
        """The parts of L_u from one rollout: the terminal cost (B,), the effort c_T (B,)
        and, with the regularizer, ``dissipation_excess`` at every state of the grid
        (T * B,), time-major; otherwise None."""
        ph, xp, cost = self.ph, self.ph.xp, self.settings.cost
        plant = (
            None if plants is None else PortHamiltonian(ph.system.with_values(plants), ph.backend)
        )
        traj = self.rollout(params, z0, plant)
        final = traj[-1]
        terminal = terminal_cost(ph, final[:, : 2 * ph.n], self.task, cost)
        if not self.regularize:
            return terminal, final[:, -1], None
        steps, batch, _ = traj.shape
        states = xp.reshape(traj[:, :, : 2 * ph.n], (steps * batch, 2 * ph.n))
        times = ph.backend.asarray(np.repeat(self.ts, batch)[:, None])
        rate = self.controller.desired_energy_rate(times, states, params, ph, self.task)
        excess = dissipation_excess(rate, state_error(ph, states, self.task), xp, cost)
        return terminal, final[:, -1], excess

    def loss(self, params: Any, z0: Array, plants: Any = None) -> Array:
        """L_u for the initial states z0 (B, 2n): a scalar array. ``plants``: the parameter
        values (name -> (B,)) of the plants the states run on (``randomize``); None: the
        model."""
        xp, cost = self.ph.xp, self.settings.cost
        terminal, effort, excess = self._terms(params, z0, plants)
        value = xp.mean(terminal)
        value = value + cost.eta * xp.mean(effort)
        if excess is not None:
            value = value + cost.lambda_diss * xp.mean(excess)
        return value

    def state_costs(self, params: Any, z0: Array) -> Array:
        """Each initial state's share of L_u on the model, shape (B,): its terminal cost,
        eta times its effort and lambda_diss times the mean of its ``dissipation_excess``
        over the grid. Their mean is ``loss`` (up to rounding)."""
        xp, cost = self.ph.xp, self.settings.cost
        terminal, effort, excess = self._terms(params, z0)
        costs = terminal + cost.eta * effort
        if excess is not None:
            per_state = xp.reshape(excess, (len(self.ts), z0.shape[0]))
            costs = costs + cost.lambda_diss * xp.mean(per_state, axis=0)
        return costs

    def initial_states(self, iteration: int, plant: PortHamiltonian | None = None) -> Array:
        """The batch of initial states of an iteration, (B, 2n), drawn on ``plant``
        (default: the model; p0 = M(q0) qdot0 on the plant each state runs on)."""
        return sample_initial_states(
            plant if plant is not None else self.ph,
            self.task,
            self.settings.batch,
            stream(self.settings.seed, "policy_batch", iteration),
        )

    def step_batch(self, iteration: int) -> tuple[Any, ...]:
        """What one optimizer step takes after the parameters: ``(z0,)``, or with
        ``randomize`` ``(z0, plants)``, the states drawn on their own plants."""
        if not self.settings.randomize:
            return (self.initial_states(iteration),)
        system, backend = self.ph.system, self.ph.backend
        if not isinstance(system, System):
            raise PhbenchError("randomize needs a model that is a phbench.System")
        rng = np.random.default_rng(stream(self.settings.seed, "policy_plants", iteration))
        draws = [system.sample_plant(rng) for _ in range(self.settings.batch)]
        plants = PortHamiltonian(plant_batch(system, draws, backend), backend)
        return self.initial_states(iteration, plants), plants.system.values

    @cached_property
    def compiled_loss(self) -> Callable[[Any, Array], Array]:
        """``loss`` compiled by the backend (jax.jit, once; unchanged on torch)."""
        return self.ph.backend.jit(self.loss)

    @cached_property
    def compiled_state_costs(self) -> Callable[[Any, Array], Array]:
        """``state_costs`` compiled by the backend (jax.jit, once; unchanged on torch)."""
        return self.ph.backend.jit(self.state_costs)

    def evaluate(self, params: Any, z0: Array) -> float:
        """L_u of numpy parameters on the initial states z0, without training."""
        backend = self.ph.backend
        return float(backend.to_numpy(self.compiled_loss(tree_map(backend.asarray, params), z0)))

    def evaluate_states(self, params: Any, z0: Array) -> np.ndarray:
        """``state_costs`` of numpy parameters on z0, without training: numpy (B,)."""
        backend = self.ph.backend
        costs = self.compiled_state_costs(tree_map(backend.asarray, params), z0)
        return np.asarray(backend.to_numpy(costs), dtype=float)


@dataclass
class TrainingResult:
    """Attributes:
    params: the trained parameters (numpy tree).
    losses: the loss before each step.
    wall_s: wall-clock seconds of the optimization (JAX: including compilation).
    skipped: the steps (1-based, as in ``losses``) whose loss or gradient was not finite
        and that changed nothing.
    dropped: per step (as ``losses``), the training states left out of it for a
        non-finite loss or gradient (``randomize``; see ``phbench.Optimizer``).
    """

    params: Any
    losses: list[float]
    wall_s: float
    skipped: list[int] = field(default_factory=list)
    dropped: list[int] = field(default_factory=list)


Checkpoint = Callable[[int, Any], None]


def train_policy(
    objective: PolicyObjective, params: Any, checkpoint: Checkpoint | None = None
) -> TrainingResult:
    """Minimize the objective from the numpy parameters ``params``; returns numpy params.

    The controller's constant keys (``Controller.constants``) are held fixed. When
    ``settings.checkpoints`` is set, ``checkpoint(step, numpy_params)`` is called after
    ``step`` = 0, checkpoints, 2 checkpoints, ..., iters optimizer steps (its time is not
    in ``wall_s``). A controller with nothing to train (every key a constant, e.g. fixed
    gains) is returned as it is, with no loss recorded."""
    backend = objective.ph.backend
    settings = objective.settings
    trainable, constants = split_constants(objective.controller, params)
    if not flatten_tree(trainable):
        if checkpoint is not None and settings.checkpoints:
            checkpoint(0, params)
        return TrainingResult(params, [], 0.0)
    fixed = tree_map(backend.asarray, constants)

    def loss(tree: Any, *batch: Array) -> Array:
        return objective.loss({**tree, **fixed}, *batch)

    optimizer = backend.optimizer(
        loss,
        backend.parameters(trainable),
        settings.optimizer,
        drop_rows=settings.randomize or settings.drop_nonfinite,
    )

    def current() -> Any:
        return {**backend.parameters_to_numpy(optimizer.params), **constants}

    paused = 0.0

    def score(step: int) -> None:
        nonlocal paused
        if checkpoint is not None and settings.is_checkpoint(step):
            mark = time.perf_counter()
            checkpoint(step, current())
            paused += time.perf_counter() - mark

    losses: list[float] = []
    skipped: list[int] = []
    dropped: list[int] = []
    in_a_row = 0
    start = time.perf_counter()
    score(0)
    for iteration in range(settings.iters):
        before, rows_before = optimizer.skipped, optimizer.dropped
        loss = optimizer.step(*objective.step_batch(iteration))
        losses.append(loss)
        dropped.append(optimizer.dropped - rows_before)
        in_a_row = in_a_row + 1 if optimizer.skipped > before else 0
        if in_a_row:
            skipped.append(iteration + 1)
        if in_a_row == MAX_SKIPPED_IN_A_ROW:
            raise PolicyDivergedError(
                f"policy loss or gradient not finite in {MAX_SKIPPED_IN_A_ROW} steps in a "
                f"row (steps {iteration + 2 - in_a_row}-{iteration + 1}, last loss {loss})"
            )
        stop = report_step(iteration + 1, settings.iters, loss)
        score(iteration + 1)
        if stop:  # a timing calibration (phbench.progress) has what it needs
            break
    wall_s = time.perf_counter() - start - paused
    return TrainingResult(current(), losses, wall_s, skipped, dropped)
