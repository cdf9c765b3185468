"""The ``policy`` experiment kind: train a controller on a known plant, evaluate on the truth.

The design model is the exact plant (``paradigm: exact``) or the plant with relative
parameter errors (``perturbed``, ``perturbation`` by role or parameter name, default the
seed's sensitivity study; ``phbench.policy.paradigms``). The policy is trained on it
(``phbench.policy.training``, gain controllers from the best point of the gain grid) and
evaluated on the TRUE plant of the run (``phbench.policy.evaluation``; the controller
computes u from its design model).

Tables: ``episodes`` (one row per test episode), ``curves`` (the policy loss per step),
``convergence`` (with option ``checkpoints``: the policy on the true plant every
``checkpoints`` steps),
``model_error`` (the design model against the truth) and ``iterations`` (the summary row);
the summary (mean effort, terminal error, success rate, final loss) also goes to ``metrics``.
The report figures' tables (``trajectories``, ``parameters`` and, for a design model that is
not the plant, ``rollout_error`` and ``model_components``) come from
``phbench.experiments.figure_data``; a learned model's parameters join ``parameters`` (component
``model``). ``certificates`` (option ``certificate``, default on) is the stability
certificate of the trained controller (``phbench.certify``), computed on the reference
backend in float64 (``Registry.reference_backend``). ``robust_episodes`` (option
``robust_plants``) scores the policy over plants drawn from the system's distribution
(``phbench.policy.evaluation.evaluate_on_sampled_plants``).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from phbench._hookspecs import hookimpl
from phbench.backend import time_grid
from phbench.errors import PhbenchError
from phbench.experiments.base import (
    ExperimentKind,
    ExperimentOptions,
    ExperimentResult,
    OptionError,
    experiment,
    kind_of,
    resolve,
)
from phbench.progress import run_progress

NETWORK_LR = 3e-3  # default learning rate of network parameters (docs/controllers.md)
SCALAR_LR = 0.1  # default learning rate of scalar parameters (the seed's later revision)
#: Options that set a ``ControllerSettings`` field of the same name.
NETWORK_OPTIONS = frozenset({"hidden", "kappa", "damping", "energy_scale"})


class PolicyOptions(ExperimentOptions):
    """Options of ``policy`` (``base.options`` of a sweep config); times in s."""

    LATER_OPTIONS = frozenset(
        {
            "method",
            "rtol",
            "atol",
            "adjoint",
            "checkpoint_steps",
            "robust_plants",
            "randomize",
            "optimizer",
            "scalar_lr",
            "weight_decay",
        }
    )

    controller: str = Field(description="controller plugin name")
    paradigm: Literal["exact", "perturbed"] = Field(
        "exact", description="design model: the plant itself, or with relative parameter errors"
    )
    perturbation: dict[str, float] | None = Field(
        None, description="relative errors by role or parameter (default: the seed's)"
    )
    hidden: int = Field(64, ge=1, description="controller hidden width")
    kappa: float = Field(0.01, gt=0, description="damping floor of oes")
    damping: Literal["tz", "z", "constant"] = Field(
        "tz", description="oes: the damping network K*(t, z), K*(z) or a constant K"
    )
    iters: int = Field(200, ge=0, description="policy optimizer steps (per phi-step)")
    batch: int = Field(64, ge=1, description="initial states per step")
    horizon: float = Field(3.0, gt=0, description="training horizon T")
    dt: float = Field(0.02, gt=0, description="step (rk4) and output interval of policy training")
    method: Literal["rk4", "dopri5"] = Field(
        "rk4", description="solver of the training rollouts (dopri5: adaptive, rtol and atol)"
    )
    rtol: float = Field(1e-7, gt=0, description="dopri5: relative tolerance")
    atol: float = Field(1e-9, gt=0, description="dopri5: absolute tolerance")
    adjoint: bool = Field(
        False, description="training gradients by the continuous adjoint, not backpropagation"
    )
    checkpoint_steps: int | None = Field(
        None,
        ge=1,
        description="rk4 steps per segment of a training rollout that backpropagation "
        "recomputes instead of storing (rk4 without adjoint; none: store every step)",
    )
    optimizer: Literal["adam", "radam"] = Field("adam", description="policy optimizer")
    lr: float | None = Field(
        None, gt=0, description="learning rate of network parameters (none: 3e-3)"
    )
    scalar_lr: float = Field(
        SCALAR_LR,
        gt=0,
        description="learning rate of scalar parameters: gains, a constant damping "
        "(Controller.scalar_parameters)",
    )
    weight_decay: float = Field(1e-4, ge=0, description="coupled L2 weight decay")
    cosine: bool = Field(
        True, description="cosine-anneal every learning rate to a hundredth of itself"
    )
    clip: float | None = Field(100.0, gt=0, description="global gradient-norm clipping")
    energy_scale: float = Field(2.0, gt=0, description="oes: V* unit / spread of H")
    eta: float = Field(1e-3, ge=0, description="effort weight")
    dissipation: bool = Field(True, description="add the dissipation regularizer L_diss")
    lambda_diss: float = Field(1.0, ge=0, description="weight of L_diss")
    rho: float = Field(
        1e-3, ge=0, description="L_diss: required dissipation rate per squared error"
    )
    gain_grid: bool = Field(True, description="gain controllers start from the gain grid")
    checkpoints: int = Field(
        0,
        ge=0,
        description="evaluate the policy on the true plant every this many steps "
        "(convergence table; 0: never)",
    )
    test: int = Field(200, ge=1, description="test initial states on the true plant")
    eval_horizon: float = Field(
        5.0, gt=0, description="length of the test episodes on the true plant"
    )
    eval_dt: float = Field(0.02, gt=0, description="rk4 step of the test episodes")
    record_states: int = Field(8, ge=1, description="initial states of the model records")
    record_horizon: float = Field(0.5, gt=0, description="horizon of the model records")
    saved_trajectories: int = Field(
        16, ge=0, description="test episodes whose closed-loop trajectories are saved"
    )
    certificate: bool = Field(True, description="compute the stability certificate")
    randomize: bool = Field(
        False,
        description="domain randomisation: each training state of a step on its own plant "
        "drawn from the system's distribution (u still from the design model); a state "
        "whose gradient is not finite is left out of its step (curves.dropped_rows)",
    )
    robust_plants: int = Field(
        0,
        ge=0,
        description="also score the policy over this many plants drawn from the system's "
        "distribution, one per test state (robust_episodes table; 0: not)",
    )

    @model_validator(mode="after")
    def _whole_steps(self) -> PolicyOptions:
        from phbench.policy.records import RecordSettings

        for key, horizon, dt in (
            ("horizon", self.horizon, self.dt),
            ("eval_horizon", self.eval_horizon, self.eval_dt),
            ("record_horizon", self.record_horizon, RecordSettings.dt),
        ):
            try:
                time_grid(horizon, dt)
            except PhbenchError as error:
                raise ValueError(f"{key}: {error}") from None
        return self

    def policy_settings(self, seed: int) -> Any:
        from phbench.optim import OptimizerSettings
        from phbench.policy.costs import CostSettings
        from phbench.policy.training import PolicySettings

        scalars = self.make_controller().scalar_parameters()
        lr = self.lr if self.lr is not None else NETWORK_LR
        return PolicySettings(
            horizon=self.horizon,
            dt=self.dt,
            batch=self.batch,
            iters=self.iters,
            method=self.method,
            rtol=self.rtol,
            atol=self.atol,
            adjoint=self.adjoint,
            checkpoint_steps=None if self.checkpoint_steps_unread() else self.checkpoint_steps,
            seed=seed,
            optimizer=OptimizerSettings(
                name=self.optimizer,
                lr=lr,
                weight_decay=self.weight_decay,
                steps=self.iters if self.cosine and self.iters > 0 else None,
                final_lr=lr / 100,
                clip=self.clip,
                groups=tuple((key, self.scalar_lr) for key in scalars),
            ),
            cost=CostSettings(
                eta=self.eta,
                dissipation=self.dissipation,
                lambda_diss=self.lambda_diss,
                rho=self.rho,
            ),
            checkpoints=self.checkpoints,
            randomize=self.randomize,
        )

    def record_settings(self) -> Any:
        from phbench.policy.records import RecordSettings

        return RecordSettings(
            states=self.record_states,
            horizon=self.record_horizon,
            test=self.test,
            eval_horizon=self.eval_horizon,
            eval_dt=self.eval_dt,
        )

    def controller_factory(self) -> Any:
        """The controller plugin's class (its traits, ``phbench.Controller``)."""
        from phbench.registry import default_registry

        return default_registry().info("controller", self.controller).factory

    def check(self, system: Any, task: Any) -> None:
        """An ``OptionError`` when the controller is unknown or does not apply to
        ``system`` (its class: n, m), so that ``validate`` refuses what a run would."""
        try:
            reason = self.controller_factory().refusal(system.n, system.m)
        except PhbenchError as error:
            raise OptionError("controller", str(error)) from None
        if reason is not None:
            raise OptionError("controller", reason)

    def check_backend(self, backend: Any) -> None:
        """An ``OptionError`` naming ``checkpoint_steps`` when the training rollouts read it
        and the backend class lacks the trait ``supports_checkpoint_steps``."""
        if self.checkpoint_steps is None or self.checkpoint_steps_unread():
            return
        if not backend.supports_checkpoint_steps:
            raise OptionError(
                "checkpoint_steps",
                f"backend {backend.name!r} does not support checkpoint_steps; leave it unset",
            )

    def checkpoint_steps_unread(self) -> str | None:
        """Why the training rollouts do not read ``checkpoint_steps`` (dopri5 or the
        adjoint store no rk4 steps to recompute), or None when they do."""
        if self.method != "rk4":
            return f"method {self.method!r} has no fixed steps to checkpoint (rk4 has)"
        if self.adjoint:
            return "the adjoint stores no steps to checkpoint (backpropagation does)"
        return None

    def unused_options(self) -> dict[str, str]:
        """Options the run ignores: ``perturbation`` unless perturbed, the network options
        the controller does not read (``Controller.settings_used``), the gain grid of a
        controller without gains, dopri5's tolerances under rk4, ``checkpoint_steps`` under
        dopri5 or the adjoint, the learning rates of parameter kinds the controller lacks,
        L_diss's weights without it."""
        controller = self.make_controller()
        name = repr(self.controller)
        unused: dict[str, str] = {}
        if self.paradigm != "perturbed":
            unused["perturbation"] = f"paradigm {self.paradigm!r} has no perturbed design model"
        for option in NETWORK_OPTIONS - controller.settings_used:
            unused[option] = f"controller {name} does not read it"
        if not controller.gain_parameters:
            unused["gain_grid"] = f"controller {name} has no gains to start from a grid"
        if self.method != "dopri5":
            unused["rtol"] = unused["atol"] = (
                f"method {self.method!r} has no tolerances (dopri5 has)"
            )
        unread = self.checkpoint_steps_unread()
        if unread:
            unused["checkpoint_steps"] = unread
        scalars = set(controller.scalar_parameters())
        if not scalars:
            unused["scalar_lr"] = f"controller {name} has no scalar parameters"
        if controller.gain_parameters:
            unused["lr"] = f"controller {name} has only scalar parameters, trained at scalar_lr"
        if not controller.passive:
            unused["dissipation"] = f"controller {name} is not passive, so it has no L_diss"
        if not (self.dissipation and controller.passive):
            unused["lambda_diss"] = unused["rho"] = (
                "L_diss is off (dissipation false, or a controller that is not passive)"
            )
        return unused

    def make_controller(self) -> Any:
        from phbench.controller import ControllerSettings

        factory = self.controller_factory()
        return factory(
            ControllerSettings(
                hidden=self.hidden,
                kappa=self.kappa,
                damping=self.damping,
                energy_scale=self.energy_scale,
                time_horizon=self.horizon,
            )
        )

    def design_system(self, system: Any) -> Any:
        """The plant the policy is trained on: ``system`` itself or its perturbed copy."""
        from phbench.policy.paradigms import SEED_PERTURBATION, perturbed_system

        if self.paradigm == "exact":
            return system
        errors = self.perturbation if self.perturbation is not None else SEED_PERTURBATION
        return perturbed_system(system, errors)

    def train_on_known_plant(
        self, system: Any, task: Any, backend: Any, seed: int, report: Any = None
    ) -> Any:
        """The ``RunResult`` of training on ``design_system`` (exact or perturbed),
        evaluated on the true ``system`` (``phbench.policy.known_plant.train_on_plant``)."""
        from phbench.policy.known_plant import train_on_plant

        return train_on_plant(
            system,
            self.design_system(system),
            self.make_controller(),
            task,
            backend,
            self.policy_settings(seed),
            self.record_settings(),
            seed=seed,
            gain_grid=self.gain_grid,
            report=report,
        )

    def design_model(self, system: Any, result: Any, backend: Any) -> Any:
        """The design model of a finished run (its ``RunResult``: a learned model's
        parameters, for kinds that learn one) bound to ``backend``; None when exact."""
        from phbench.core import PortHamiltonian

        if self.paradigm == "exact":
            return None
        return PortHamiltonian(self.design_system(system), backend)

    def figure_tables(self, system: Any, task: Any, backend: Any, result: Any) -> dict[str, Any]:
        """The tables of ``phbench.experiments.figure_data`` for a finished run."""
        import pandas as pd

        from phbench.core import PortHamiltonian
        from phbench.experiments.figure_data import (
            FigureSettings,
            figure_tables,
            parameter_table,
        )
        from phbench.policy.evaluation import evaluate_on_sampled_plants

        design = self.design_model(system, result, backend) if result.status == "ok" else None
        sizes = FigureSettings(self.saved_trajectories, self.test, self.eval_horizon, self.eval_dt)
        plant = PortHamiltonian(system, backend)
        controller = self.make_controller()
        tables = figure_tables(controller, result.policy_params, plant, design, task, sizes)
        if result.model_params is not None:
            model_rows = parameter_table(result.model_params, "model")
            tables["parameters"] = pd.concat([tables["parameters"], model_rows], ignore_index=True)
        if self.certificate and result.status == "ok":
            tables["certificates"] = self.certificate_table(system, task, result)
        if self.robust_plants and result.status == "ok":
            tables["robust_episodes"] = evaluate_on_sampled_plants(
                controller,
                result.policy_params,
                plant,
                task,
                model=design,
                count=self.robust_plants,
                horizon=self.eval_horizon,
                dt=self.eval_dt,
            )
        return tables

    def certificate_settings(self) -> Any:
        """``phbench.certify`` settings: D the task's initial box, t in [0, horizon], this
        run's rho and test episodes."""
        from phbench.certify import CertifySettings, DomainSettings

        return CertifySettings(
            DomainSettings(horizon=self.horizon),
            rho=self.rho,
            test=self.test,
            eval_horizon=self.eval_horizon,
            eval_dt=self.eval_dt,
        )

    def certificate_table(self, system: Any, task: Any, result: Any) -> Any:
        """The certificate of the trained controller, on the reference backend in float64 (the
        design model rebound there)."""
        from phbench.certify import certify
        from phbench.core import PortHamiltonian
        from phbench.registry import default_registry

        backend = default_registry().reference_backend()
        plant = PortHamiltonian(system, backend)
        design = self.design_model(system, result, backend) or plant
        controller = self.make_controller()
        settings = self.certificate_settings()
        return certify(controller, result.policy_params, plant, design, task, settings)


def result_tables(result: Any, figures: dict[str, Any]) -> ExperimentResult:
    """The tables and metrics of a ``RunResult`` (summary of its last record), plus the
    figure tables ``figures``."""
    last = result.iterations.iloc[-1]
    metrics = {
        key: float(last[key])
        for key in result.iterations.columns
        if key not in ("iteration", "phase", "seconds")
    }
    tables = {
        "episodes": result.episodes,
        "curves": result.curves,
        "model_error": result.model_error,
        "iterations": result.iterations,
    } | figures
    if len(result.convergence):
        tables["convergence"] = result.convergence
    return ExperimentResult(tables, metrics, result.status, step_note(result.message, metrics))


def step_note(message: str, metrics: dict[str, float]) -> str:
    """The run's message, with a note when its evaluation depends on the integrator's step:
    halving eval_dt moves its success rate or mean effort by more than the tolerances of
    ``phbench.policy.evaluation``."""
    from phbench.policy.evaluation import step_dependent

    if not step_dependent(metrics):
        return message
    success = metrics["step_success_change"]
    effort = metrics["step_effort_change"]
    note = (
        f"evaluation depends on the step: halving eval_dt moves the success rate by "
        f"{success:.1%} and the mean effort by {effort:.1%} "
        f"({metrics['step_sensitive_rate']:.1%} of the test episodes change)"
    )
    return "; ".join(filter(None, (message, note)))


def run_known_plant(options: PolicyOptions, spec: dict[str, Any]) -> ExperimentResult:
    """One ``policy`` run of a resolved spec with its validated ``options`` (an instance of
    ``PolicyOptions`` or of a subclass that changes how a step is set up)."""
    system, task, backend = resolve(spec)
    with run_progress(phases=1, iterations=0) as report:
        result = options.train_on_known_plant(system, task, backend, spec["seed"], report)
    return result_tables(result, options.figure_tables(system, task, backend, result))


@experiment("policy", options=PolicyOptions, version="3", command="train-policy")
def run_policy(spec: dict[str, Any]) -> ExperimentResult:
    """Train a controller on the exact or perturbed plant; evaluate it on the true plant."""
    return run_known_plant(PolicyOptions.model_validate(spec["experiment"]["options"]), spec)


@hookimpl
def phbench_experiments() -> list[ExperimentKind]:
    """This module's experiment kind (registered through the entry point ``policy``)."""
    return [kind_of(run_policy)]
