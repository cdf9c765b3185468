"""The co-learning loop (paper Section 3, Fig. 1) for any system and controller plugin.

Phase 0 (warm-up): ``warmup_states`` initial states from the task, each rolled out on the
TRUE plant under every constant input of ``input_levels`` for ``step_horizon`` s
(``step_excitation``); the learned model (``model``: a model plugin and its settings,
``phbench.learned_model.ModelChoice``) is fitted to it (``warmup_fit``) and the
initial policy phi_0 is made on the warm-up model (``phbench.policy.known_plant``).

Phase 1, k = 1..K (``iters``), ``mode = "alternating"``:

(a) theta-step: ``policy_trajectories`` initial states rolled out on the TRUE plant under
    the current policy for ``policy_horizon`` s join the policy-excited pool (windows that
    are not finite or leave |z| < ``BLOW_UP`` are left out and counted, the iterations'
    ``dropped_windows``: a policy designed on a poor model can blow the plant up); the model is
    refitted (``refit``, warm start) on the mixture of ``steps.mixture``; phi frozen, its
    fixed constants (the controller's units, ``Controller.constants``) computed again on
    the refitted model (``phbench.control_helpers.constants_on``);
(b) phi-step: the policy is re-optimized (``policy``, warm start) on the updated model with
    the task cost plus the dissipation regularizer; theta frozen. A step whose loss is not
    finite is taken again without the states whose closed loop on the learned model is
    not (``PolicySettings.drop_nonfinite``; counted in the curves' ``dropped_rows``). When
    no state keeps a finite loss for ``MAX_SKIPPED_IN_A_ROW`` steps in a row, the run ends
    ``diverged`` with the policy of the step before, as after a diverged model fit.

``mode = "joint"`` replaces (a) + (b) by one ``joint`` phase on the same data
(``steps.joint_step``), the constants computed on the model it starts from. After Phase 0
and after every phase the records of ``phbench.policy.recorder`` are taken; the policy is
always evaluated on the true plant. At the end (phase ``final``), the warm-up model and the
final model are scored on the same closed-loop data of the final policy: what policy-aware
data bought the model.

The exact and perturbed paradigms train the policy once on a known plant
(``phbench.policy.known_plant.train_on_plant``) and record the same tables, so every
paradigm is compared on the same footing.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

from phbench.backend import Backend
from phbench.colearn.steps import (
    bind,
    bounded_windows,
    concatenate,
    joint_step,
    mixture,
    windows,
)
from phbench.control_helpers import constants_on
from phbench.controller import Controller
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.learned_model import ModelChoice
from phbench.models.data import collect, step_excitation
from phbench.models.training import TrainSettings, fit
from phbench.policy.evaluation import BLOW_UP
from phbench.policy.known_plant import initial_policy, phi_step
from phbench.policy.recorder import Recorder, RunResult
from phbench.policy.records import RecordSettings, policy_of
from phbench.policy.training import PolicyDivergedError, PolicySettings
from phbench.progress import Reporter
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
    model: the learned model: a model plugin and its settings (default: the default model
        plugin with its default settings).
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
    model: ModelChoice = field(default_factory=ModelChoice.named)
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


def colearn(
    system: System,
    controller: Controller,
    task: Task,
    backend: Backend,
    settings: ColearnSettings | None = None,
    report: Reporter | None = None,
) -> RunResult:
    """Run Phase 0 and K iterations of Phase 1 (see the module) against the plant ``system``."""
    settings = settings or ColearnSettings()
    plant = PortHamiltonian(system, backend)
    record = Recorder(controller, plant, task, settings.records, report)
    data_options = {"horizon": settings.step_horizon, "dt": settings.data_dt}
    with backend.no_graph():
        step = step_excitation(
            plant,
            task,
            settings.warmup_states,
            seed=stream(settings.seed, "warmup_data"),
            **data_options,
        )
    model = settings.model.create(system, stream(settings.seed, "model_init"))
    fitted = fit(model, step, backend, settings.warmup_fit)
    theta = fitted.params
    design = bind(model, theta, backend)
    phi = initial_policy(
        controller, design, task, settings.policy, settings.seed, settings.gain_grid
    )
    record(0, "warmup", design, phi, fitted.history, plant_trajectories=len(step))
    warmup_design = design
    if fitted.status == "diverged":
        return record.result(phi, theta, "diverged", f"warm-up fit {fitted.message}")

    phi_settings = replace(settings.policy, drop_nonfinite=True)
    pool = None
    dropped_windows = 0  # policy-excited windows left out (blown up on the true plant)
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
        cut, left_out = bounded_windows(windows(excited, length), BLOW_UP)
        dropped_windows += left_out
        used = {
            "plant_trajectories": len(step) + k * settings.policy_trajectories,
            "dropped_windows": dropped_windows,
        }
        pool = cut if pool is None else concatenate([pool, cut])
        data = mixture(step, pool, settings.mix, stream(settings.seed, "mixture", k))
        if settings.mode == "joint":
            phi = constants_on(controller, phi, design, task)  # the units of the current model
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
            record(k, "joint", design, phi, losses, **used)
            continue
        fitted = fit(model.with_params(theta), data, backend, settings.refit)
        theta = fitted.params
        design = bind(model, theta, backend)
        phi = constants_on(controller, phi, design, task)
        record(k, "theta", design, phi, fitted.history, **used)
        if fitted.status == "diverged":
            return record.result(phi, theta, "diverged", f"theta-step {k} fit {fitted.message}")
        checkpoint = record.checkpoint(k, "phi", design)
        try:
            trained = phi_step(controller, design, task, phi_settings, phi, k, checkpoint)
        except PolicyDivergedError as error:  # no state of the design model's closed loop is finite
            return record.result(phi, theta, "diverged", f"phi-step {k}: {error}")
        phi = trained.params
        record(k, "phi", design, phi, trained.losses, trained.skipped, trained.dropped, **used)
    if settings.iters:
        models = {"warmup": warmup_design, "final": design}
        record.compare_models(settings.iters, models, design, phi)
    return record.result(phi, theta)
