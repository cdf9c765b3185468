"""The co-learning loop (paper Section 3, Fig. 1) for any system and controller plugin.

Phase 0 (warm-up): ``warmup_states`` initial states from the task, each rolled out on the
TRUE plant under every constant input of ``input_levels`` for ``step_horizon`` s
(``step_excitation``); the ``NeuralPH`` model is fitted to it (``warmup_fit``) and the
initial policy phi_0 is made on the warm-up model (``steps.initial_policy``).

Phase 1, k = 1..K (``iters``), ``mode = "alternating"``:

(a) theta-step: ``policy_trajectories`` initial states rolled out on the TRUE plant under
    the current policy for ``policy_horizon`` s join the policy-excited pool; the model is
    refitted (``refit``, warm start) on the mixture of ``steps.mixture``; phi frozen;
(b) phi-step: the policy is re-optimized (``policy``, warm start) on the updated model with
    the task cost plus the dissipation regularizer; theta frozen.

``mode = "joint"`` replaces (a) + (b) by one ``joint`` phase on the same data
(``steps.joint_step``). After Phase 0 and after every phase the records of
``phbench.colearn.records`` are taken; the policy is always evaluated on the true plant.
At the end (phase ``final``), the warm-up model and the final model are scored on the same
closed-loop data of the final policy: what policy-aware data bought the model.

Exact and perturbed paradigms (``train_on_plant``) train the policy once on a known plant
(phase ``phi``, iteration 0) and record the same tables, so every paradigm is compared on
the same footing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Literal

import pandas as pd

from phbench.backend import Backend
from phbench.colearn.progress import Reporter
from phbench.colearn.records import (
    RecordSettings,
    evaluate_policy,
    model_error_rows,
    policy_of,
)
from phbench.colearn.steps import (
    bind,
    concatenate,
    curve_rows,
    initial_policy,
    joint_step,
    mixture,
    phi_step,
    windows,
)
from phbench.controller import Controller
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.models.data import collect, step_excitation
from phbench.models.neural_ph import NeuralPH, NeuralPHSettings, init_params
from phbench.models.training import TrainSettings, fit
from phbench.policy.training import Checkpoint, PolicySettings
from phbench.seeds import stream
from phbench.simulate import sample_initial_states
from phbench.system import System, Task

Mode = Literal["alternating", "joint"]
MODES: tuple[str, ...] = ("alternating", "joint")


@dataclass(frozen=True)
class ColearnSettings:
    """Attributes (times in s):
    iters: K, the outer iterations of Phase 1.
    mode: ``alternating`` (the paper's) or ``joint`` (the naive end-to-end ablation).
    warmup_states: initial states of the step excitation (x 5^m inputs each).
    step_horizon, data_dt: length and sampling step of the step-excited trajectories.
    policy_trajectories: policy-excited rollouts on the true plant per iteration.
    policy_horizon: their length (cut into windows of the step trajectories' length).
    mix: fraction of policy-excited trajectories in the theta-step data, in [0, 1].
    model: the NeuralPH architecture.
    warmup_fit, refit: the model fits of Phase 0 and of each theta-step.
    policy: the phi-step (and joint-step) optimization.
    gain_grid: start gain controllers from the best point of the coarse gain grid.
    records: sizes of the per-phase records.
    seed: seed of the model initialisation, data and policy initialisation.
    """

    iters: int = 3
    mode: Mode = "alternating"
    warmup_states: int = 64
    step_horizon: float = 0.15
    data_dt: float = 0.01
    policy_trajectories: int = 32
    policy_horizon: float = 1.5
    mix: float = 0.5
    model: NeuralPHSettings = field(default_factory=NeuralPHSettings)
    warmup_fit: TrainSettings = field(default_factory=TrainSettings)
    refit: TrainSettings = field(default_factory=lambda: TrainSettings(epochs=30))
    policy: PolicySettings = field(default_factory=PolicySettings)
    gain_grid: bool = True
    records: RecordSettings = field(default_factory=RecordSettings)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.iters < 0 or self.warmup_states < 1 or self.policy_trajectories < 1:
            raise PhbenchError("iters must be >= 0, warmup_states and policy_trajectories >= 1")
        if self.mode not in MODES:
            raise PhbenchError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if not 0 <= self.mix <= 1:
            raise PhbenchError(f"mix must be in [0, 1], got {self.mix!r}")
        if self.policy_horizon < self.step_horizon:
            raise PhbenchError("policy_horizon must be at least step_horizon")

    def phases(self) -> int:
        """How many phases a run has: the warm-up and one or two per iteration."""
        return 1 + self.iters * (1 if self.mode == "joint" else 2)


@dataclass
class ColearnResult:
    """What a co-learning (or fixed-paradigm) run produced.

    Attributes:
        policy_params: the final controller parameters (numpy tree).
        model_params: the final NeuralPH parameters (None for exact / perturbed).
        episodes: the final policy's test episodes on the true plant.
        iterations: one row per record: ``iteration``, ``phase``, ``loss`` (the phase's
            last training loss), ``seconds`` (cumulative wall time) and the policy summary
            on the true plant (``summarize``: effort_u2, ..., success_rate).
        model_error: one row per record, model and distribution (``step``, ``policy``):
            ``iteration``, ``phase``, ``model`` (``current``: the model of that phase; in
            phase ``final``: ``warmup`` and ``final``), ``distribution`` and
            ``records.MODEL_ERROR_COLUMNS``.
        curves: loss per step of every phase (``steps.curve_rows``).
        convergence: the policy on the true plant at the checkpoints of every policy
            optimization (``PolicySettings.checkpoints``): ``iteration``, ``phase``,
            ``step`` and the ``summarize`` columns; empty without checkpoints.
        status: ``ok``, or ``diverged`` when a model fit diverged.
        message: why it diverged.
    """

    policy_params: Any
    model_params: Any
    episodes: pd.DataFrame
    iterations: pd.DataFrame
    model_error: pd.DataFrame
    curves: pd.DataFrame
    convergence: pd.DataFrame = field(default_factory=pd.DataFrame)
    status: str = "ok"
    message: str = ""


class _Recorder:
    """Collects the records of a run, one call per finished phase."""

    def __init__(
        self,
        controller: Controller,
        plant: PortHamiltonian,
        task: Task,
        settings: RecordSettings,
        report: Reporter | None,
    ) -> None:
        self.controller, self.plant, self.task = controller, plant, task
        self.settings, self.report = settings, report
        self.start = time.perf_counter()
        self.iterations: list[dict[str, Any]] = []
        self.errors: list[dict[str, Any]] = []
        self.curves: list[pd.DataFrame] = []
        self.convergence: list[dict[str, Any]] = []
        self.episodes = pd.DataFrame()

    def __call__(
        self,
        iteration: int,
        phase: str,
        design: PortHamiltonian,
        params: Any,
        curve: pd.DataFrame | list[float],
    ) -> None:
        frame = curve_rows(iteration, phase, curve)
        self.curves.append(frame)
        loss = float(frame["loss"].iloc[-1]) if len(frame) else float("nan")
        policy = policy_of(self.controller, params, design, self.task)
        key = {"iteration": iteration, "phase": phase}
        for row in model_error_rows(
            self.plant, {"current": design}, policy, self.task, self.settings
        ):
            self.errors.append(key | row)
        self.episodes, summary = evaluate_policy(
            self.controller, params, self.plant, design, self.task, self.settings
        )
        seconds = time.perf_counter() - self.start
        self.iterations.append(key | {"loss": loss, "seconds": seconds} | summary)
        if self.report is not None:
            self.report(phase, iteration, loss)

    def checkpoint(self, iteration: int, phase: str, design: PortHamiltonian) -> Checkpoint:
        """The ``train_policy`` callback that scores the policy designed on ``design`` on
        the true plant at each checkpoint step (rows of ``convergence``)."""

        def score(step: int, params: Any) -> None:
            _, summary = evaluate_policy(
                self.controller, params, self.plant, design, self.task, self.settings
            )
            self.convergence.append(
                {"iteration": iteration, "phase": phase, "step": step} | summary
            )

        return score

    def compare_models(
        self,
        iteration: int,
        models: dict[str, PortHamiltonian],
        design: PortHamiltonian,
        params: Any,
    ) -> None:
        """Rows of phase ``final``: each of ``models`` on the closed loop of the final policy
        (designed on ``design``), on the same record data."""
        policy = policy_of(self.controller, params, design, self.task)
        key = {"iteration": iteration, "phase": "final"}
        for row in model_error_rows(self.plant, models, policy, self.task, self.settings):
            self.errors.append(key | row)

    def result(self, policy: Any, model: Any, status: str = "ok", message: str = "") -> Any:
        return ColearnResult(
            policy,
            model,
            self.episodes,
            pd.DataFrame(self.iterations),
            pd.DataFrame(self.errors),
            pd.concat(self.curves, ignore_index=True),
            pd.DataFrame(self.convergence),
            status,
            message,
        )


def colearn(
    system: System,
    controller: Controller,
    task: Task,
    backend: Backend,
    settings: ColearnSettings | None = None,
    report: Reporter | None = None,
) -> ColearnResult:
    """Run Phase 0 and K iterations of Phase 1 (see the module) against the plant ``system``."""
    settings = settings or ColearnSettings()
    plant = PortHamiltonian(system, backend)
    record = _Recorder(controller, plant, task, settings.records, report)
    data_options = {"horizon": settings.step_horizon, "dt": settings.data_dt}
    with backend.no_graph():
        step = step_excitation(
            plant,
            task,
            settings.warmup_states,
            seed=stream(settings.seed, "warmup_data"),
            **data_options,
        )
    model = NeuralPH(
        system,
        settings.model,
        init_params(system, settings.model, stream(settings.seed, "model_init")),
    )
    fitted = fit(model, step, backend, settings.warmup_fit)
    theta = fitted.params
    design = bind(model, theta, backend)
    phi = initial_policy(
        controller, design, task, settings.policy, settings.seed, settings.gain_grid
    )
    record(0, "warmup", design, phi, fitted.history)
    warmup_design = design
    if fitted.status == "diverged":
        return record.result(phi, theta, "diverged", f"warm-up fit {fitted.message}")

    pool = None
    length = len(step.t)
    for k in range(1, settings.iters + 1):
        z0 = sample_initial_states(
            plant, task, settings.policy_trajectories, stream(settings.seed, "policy_data", k)
        )
        with backend.no_graph():
            excited = collect(
                plant,
                policy_of(controller, phi, design, task),
                z0,
                settings.policy_horizon,
                settings.data_dt,
            )
        cut = windows(excited, length)
        pool = cut if pool is None else concatenate([pool, cut])
        data = mixture(step, pool, settings.mix, stream(settings.seed, "mixture", k))
        if settings.mode == "joint":
            tree, losses = joint_step(
                model.with_params(theta),
                controller,
                task,
                backend,
                data,
                {"model": theta, "policy": phi},
                settings.policy,
                settings.refit.batch_size,
                k,
            )
            theta, phi = tree["model"], tree["policy"]
            design = bind(model, theta, backend)
            record(k, "joint", design, phi, losses)
            continue
        fitted = fit(model.with_params(theta), data, backend, settings.refit)
        theta = fitted.params
        design = bind(model, theta, backend)
        record(k, "theta", design, phi, fitted.history)
        if fitted.status == "diverged":
            return record.result(phi, theta, "diverged", f"theta-step {k} fit {fitted.message}")
        checkpoint = record.checkpoint(k, "phi", design)
        trained = phi_step(controller, design, task, settings.policy, phi, k, checkpoint)
        phi = trained.params
        record(k, "phi", design, phi, trained.losses)
    if settings.iters:
        models = {"warmup": warmup_design, "final": design}
        record.compare_models(settings.iters, models, design, phi)
    return record.result(phi, theta)


def train_on_plant(
    system: System,
    design_system: System,
    controller: Controller,
    task: Task,
    backend: Backend,
    policy: PolicySettings,
    records: RecordSettings,
    *,
    seed: int = 0,
    gain_grid: bool = True,
    report: Reporter | None = None,
) -> ColearnResult:
    """The exact (``design_system`` = ``system``) or perturbed paradigm: train the policy
    on the known ``design_system``, evaluate it on the true ``system`` (phase ``phi``)."""
    plant = PortHamiltonian(system, backend)
    design = PortHamiltonian(design_system, backend)
    record = _Recorder(controller, plant, task, records, report)
    phi = initial_policy(controller, design, task, policy, seed, gain_grid)
    trained = phi_step(
        controller, design, task, policy, phi, 0, record.checkpoint(0, "phi", design)
    )
    record(0, "phi", design, trained.params, trained.losses)
    return record.result(trained.params, None)
