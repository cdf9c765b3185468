"""The ``colearn`` experiment kind: the co-learning loop, or a fixed paradigm for reference.

``paradigm: learned`` (default) runs ``phbench.colearn.loop.colearn`` (Phase 0 and ``rounds``
outer iterations; ``mode: joint`` for the naive end-to-end ablation) on the learned model
``model`` (a model plugin; ``model_options`` are its settings beside the widths
``model_hidden`` x ``model_layers``); ``exact`` and
``perturbed`` train on a known plant as the ``policy`` kind does, so one config can sweep
the paradigms. Every option of ``policy`` applies (``iters`` is the policy steps per
phi-step). Its phases and their steps are reported on stderr while the run goes on
(``phbench.progress.run_progress``). Tables: ``episodes`` (final policy on the true plant),
``curves`` (loss per step of every phase), ``model_error`` (per phase and distribution),
``iterations`` (the policy summary per phase) and the figure tables of ``policy``; a
diverged model fit marks the run ``diverged`` (its figure tables then leave the model out).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from phbench._hookspecs import hookimpl
from phbench.experiments.base import (
    ExperimentKind,
    ExperimentResult,
    OptionError,
    experiment,
    kind_of,
    model_check,
    resolve,
)
from phbench.experiments.policy import PolicyOptions, result_tables
from phbench.progress import run_progress
from phbench.registry import DEFAULT_MODEL

#: The options only the co-learning loop (``paradigm: learned``) reads.
LOOP_OPTIONS = (
    "model",
    "model_options",
    "mode",
    "rounds",
    "warmup_states",
    "step_horizon",
    "policy_trajectories",
    "policy_horizon",
    "mix",
    "model_hidden",
    "model_layers",
    "warmup_epochs",
    "refit_epochs",
    "model_batch",
    "model_lr",
)


class ColearnOptions(PolicyOptions):
    """Options of ``colearn``: those of ``policy`` plus the loop's (times in s)."""

    LATER_OPTIONS = PolicyOptions.LATER_OPTIONS | {"model", "model_options"}

    paradigm: Literal["exact", "perturbed", "learned"] = Field(  # type: ignore[assignment]
        "learned", description="design model: co-learned (``model``), the plant, or perturbed"
    )
    model: str = Field(DEFAULT_MODEL, description="the learned model's plugin (learned)")
    model_options: dict[str, Any] = Field(
        {}, description="settings of the model plugin besides its widths"
    )
    mode: Literal["alternating", "joint"] = Field(
        "alternating", description="the loop, or the naive end-to-end ablation"
    )
    rounds: int = Field(3, ge=0, description="K, outer iterations of Phase 1")
    warmup_states: int = Field(64, ge=1, description="step-excitation initial states")
    step_horizon: float = Field(0.15, gt=0, description="length of the step trajectories")
    policy_trajectories: int = Field(32, ge=1, description="policy rollouts per iteration")
    policy_horizon: float = Field(1.5, gt=0, description="length of the policy rollouts")
    mix: float = Field(0.5, ge=0, le=1, description="policy-excited fraction of theta data")
    model_hidden: int = Field(64, ge=1, description="width of every model hidden layer")
    model_layers: int = Field(2, ge=1, description="hidden layers of every model network")
    warmup_epochs: int = Field(100, ge=1, description="epochs of the Phase 0 model fit")
    refit_epochs: int = Field(30, ge=1, description="epochs of each theta-step refit")
    model_batch: int = Field(256, ge=1, description="trajectories per model minibatch")
    model_lr: float = Field(1e-3, gt=0, description="learning rate of the model")

    @model_validator(mode="after")
    def _randomize_on_a_known_plant(self) -> ColearnOptions:
        if self.randomize and self.paradigm == "learned":
            raise ValueError(
                "randomize: draws plants around a known design model; use paradigm exact "
                "or perturbed"
            )
        return self

    def check(self, system: Any, task: Any) -> None:
        """The controller's checks, and with ``learned``: the model plugin and its options
        exist, and the model carries the structure the controller needs."""
        super().check(system, task)
        if self.paradigm != "learned":
            return
        structure = model_check(self.model, self.model_choice)
        reason = self.controller_factory().refusal(system.n, system.m, structure)
        if reason is not None:
            raise OptionError("model", f"model {self.model!r}: {reason}")

    def unused_options(self) -> dict[str, str]:
        """Those of ``policy`` (``perturbation`` unless perturbed) and, unless ``learned``,
        the options of the loop and its model."""
        unused = super().unused_options()
        if self.paradigm != "learned":
            reason = f"paradigm {self.paradigm!r} does not run the co-learning loop"
            unused.update(dict.fromkeys(LOOP_OPTIONS, reason))
        return unused

    def model_choice(self) -> Any:
        """The learned model: the plugin ``model`` with ``model_options`` and the widths."""
        from phbench.learned_model import ModelChoice

        widths = (self.model_hidden,) * self.model_layers
        return ModelChoice.named(self.model, widths, **self.model_options)

    def colearn_settings(self, seed: int) -> Any:
        from phbench.colearn.loop import ColearnSettings
        from phbench.models.training import TrainSettings

        model = self.model_choice()

        def fit(epochs: int) -> TrainSettings:
            return TrainSettings(
                epochs=epochs, batch_size=self.model_batch, lr=self.model_lr, seed=seed
            )

        return ColearnSettings(
            iters=self.rounds,
            mode=self.mode,
            warmup_states=self.warmup_states,
            step_horizon=self.step_horizon,
            policy_trajectories=self.policy_trajectories,
            policy_horizon=self.policy_horizon,
            mix=self.mix,
            model=model,
            warmup_fit=fit(self.warmup_epochs),
            refit=fit(self.refit_epochs),
            policy=self.policy_settings(seed),
            gain_grid=self.gain_grid,
            records=self.record_settings(),
            seed=seed,
        )

    def design_model(self, system: Any, result: Any, backend: Any) -> Any:
        """The learned model (or the known one of ``exact`` / ``perturbed``), bound."""
        if self.paradigm != "learned":
            return super().design_model(system, result, backend)
        from phbench.colearn.steps import bind

        model = self.model_choice().of(system, result.model_params)
        return bind(model, result.model_params, backend)


def run_options(
    options: ColearnOptions, system: Any, task: Any, backend: Any, seed: int, report: Any = None
) -> Any:
    """The ``RunResult`` of one run of any paradigm."""
    from phbench.colearn.loop import colearn

    controller = options.make_controller()
    if options.paradigm == "learned":
        settings = options.colearn_settings(seed)
        return colearn(system, controller, task, backend, settings, report)
    return options.train_on_known_plant(system, task, backend, seed, report)


@experiment("colearn", options=ColearnOptions, version="3", command="colearn")
def run_colearn(spec: dict[str, Any]) -> ExperimentResult:
    """Co-learn a pH model and a controller (or train on a known plant); evaluate on the truth."""
    options = ColearnOptions.model_validate(spec["experiment"]["options"])
    system, task, backend = resolve(spec)
    learned = options.paradigm == "learned"
    phases = options.colearn_settings(spec["seed"]).phases() if learned else 1
    with run_progress(phases, options.rounds if learned else 0) as report:
        result = run_options(options, system, task, backend, spec["seed"], report)
    return result_tables(result, options.figure_tables(system, task, backend, result))


@hookimpl
def phbench_experiments() -> list[ExperimentKind]:
    """This module's experiment kind (registered through the entry point ``colearn``)."""
    return [kind_of(run_colearn)]
