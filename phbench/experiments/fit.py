"""The ``fit`` experiment kind: learn a model of the run's plant, score it.

The model is the plugin ``model`` (default: the default model plugin). Its settings are
``model_options`` and the architecture options below that are not at their default
(``damping``, ``spring``, ``mass_hidden``, ``potential_hidden``, ``input_hidden``: settings
of the structured pH model, whose defaults they equal; set for a model without them, they
are refused in one line naming them).

One run is ``phbench.models.study.learn_model``: step-excited data (the run seed draws the
initial states, the initialisation, the split and the minibatches), a fit, and the model
against the plant on the fixed test states (the same for every seed, so runs are paired).

Tables: ``curves`` (train and validation loss per epoch), ``rollout_error`` (Err(t) and
Plain(t) per time, mean and 2.5/97.5 % quantiles over the rollouts), ``component_error``
(M^-1, grad V, g, D per grid point, raw and aligned; pH models only). Metrics
(``metric.*``, compared by ``phbench report``): ``err_step_horizon`` (Err at the data's
step horizon, the end of what the model was trained on), ``err_1s``, ``err_final`` (at
``eval_horizon``; a metric whose time lies past ``eval_horizon`` is absent, not the last
value: ``err_1s`` of a 0.5 s evaluation), ``plain_final``, ``best_val_loss``, ``fit_s``
and ``<component>_error`` (relative RMS, aligned) for M^-1, grad V and g (pH models
only). A diverged fit marks the run ``diverged``.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from phbench._hookspecs import hookimpl
from phbench.experiments.base import (
    ExperimentKind,
    ExperimentOptions,
    ExperimentResult,
    OptionError,
    experiment,
    kind_of,
    model_check,
    resolve,
)
from phbench.progress import run_progress
from phbench.registry import DEFAULT_MODEL

Widths = list[int]
#: The options that are settings of the model plugin, passed on only when set.
ARCHITECTURE_OPTIONS: tuple[str, ...] = (
    "damping",
    "spring",
    "mass_hidden",
    "potential_hidden",
    "input_hidden",
)


class FitOptions(ExperimentOptions):
    """Options of ``fit`` (``base.options`` of a sweep config); times in s."""

    LATER_OPTIONS = frozenset({"model", "model_options"})

    model: str = Field(DEFAULT_MODEL, description="the learned model's plugin")
    model_options: dict[str, Any] = Field(
        {}, description="settings of the model plugin (beside the architecture options)"
    )
    trajectories: int = Field(512, ge=1, description="initial states of the step data")
    step_horizon: float = Field(0.15, gt=0, description="length of each step trajectory")
    observation: Literal["momentum", "velocity"] = Field(
        "momentum", description="data of (q, p) or of (q, qdot)"
    )
    noise: float = Field(0.0, ge=0, description="measurement noise standard deviation")
    loss: Literal["derivative", "rollout"] = Field(
        "derivative", description="match dz/dt at every sample, or short rollouts of data windows"
    )
    epochs: int = Field(100, ge=1, description="passes over the training data (at most)")
    patience: int = Field(20, ge=1, description="epochs without a better validation loss")
    batch_size: int = Field(256, ge=1, description="trajectories per minibatch")
    optimizer: Literal["adam", "radam"] = Field("adam", description="the model's optimizer")
    lr: float = Field(1e-3, gt=0, description="learning rate")
    damping: Literal["constant", "state", "none"] = Field(
        "constant", description="learned D: softplus diagonal, L_D(q)^T L_D(q), or none"
    )
    spring: bool = Field(True, description="learned joint spring for non-periodic angles")
    mass_hidden: Widths = Field([300, 300, 300], min_length=1, description="M^-1 widths")
    potential_hidden: Widths = Field([50, 50], min_length=1, description="V network widths")
    input_hidden: Widths = Field([400, 400], min_length=1, description="g network widths")
    eval_states: int = Field(512, ge=1, description="test rollouts")
    eval_horizon: float = Field(3.0, gt=0, description="length of the test rollouts")

    def model_choice(self) -> Any:
        """The model plugin with ``model_options`` and the architecture options that are not
        at their default (a run's spec holds every option, so "set" means "not default")."""
        from phbench.learned_model import ModelChoice

        fields = type(self).model_fields
        chosen = {
            key: getattr(self, key)
            for key in ARCHITECTURE_OPTIONS
            if getattr(self, key) != fields[key].get_default()
        }
        return ModelChoice.named(self.model, **chosen, **self.model_options)

    def check(self, system: Any, task: Any) -> None:
        """The model plugin and its settings exist; velocity data needs a pH model."""
        structure = model_check(self.model, self.model_choice, ARCHITECTURE_OPTIONS)
        if self.observation == "velocity" and structure != "port_hamiltonian":
            raise OptionError(
                "observation",
                f"velocity data needs a port_hamiltonian model to map qdot to p; model "
                f"{self.model!r} is {structure}",
            )

    def train_settings(self, seed: int) -> Any:
        from phbench.models import TrainSettings

        return TrainSettings(
            loss=self.loss,
            epochs=self.epochs,
            patience=self.patience,
            batch_size=self.batch_size,
            optimizer=self.optimizer,
            lr=self.lr,
            seed=seed,
        )


#: how far past the last evaluated time (s) a metric's time may lie (the time grid's rounding)
HORIZON_TOLERANCE_S = 1e-9


def study_metrics(study: Any, options: FitOptions) -> dict[str, float]:
    """The run's summary numbers (see the module)."""
    from phbench.models.evaluation import component_summary
    from phbench.models.study import error_at

    errors = study.rollout_error
    reached = float(errors["t"].max())
    at_horizons = {"err_step_horizon": options.step_horizon, "err_1s": 1.0}
    metrics = {  # a horizon past the evaluated rollouts is no metric (not the last value)
        name: error_at(errors, horizon)
        for name, horizon in at_horizons.items()
        if horizon <= reached + HORIZON_TOLERANCE_S
    }
    metrics |= {
        "err_final": error_at(errors, options.eval_horizon),
        "plain_final": error_at(errors, options.eval_horizon, "plain_mean"),
        "best_val_loss": float(study.fit.best_val_loss),
        "fit_s": float(study.fit.seconds),
    }
    if len(study.component_error):
        summary = component_summary(study.component_error).set_index("component")
        for name in ("mass_inv", "grad_potential", "input_matrix"):
            metrics[f"{name}_error"] = float(summary.loc[name, "aligned_relative"])
    return metrics


@experiment("fit", options=FitOptions, version="2", command="fit-model")
def run_fit(spec: dict[str, Any]) -> ExperimentResult:
    """Fit the model to step-excited data of the plant; score it against the plant."""
    from phbench.models.study import DataSettings, EvalSettings, learn_model

    options = FitOptions.model_validate(spec["experiment"]["options"])
    system, task, backend = resolve(spec)
    seed = spec["seed"]
    data = DataSettings(
        options.trajectories, options.step_horizon, options.observation, options.noise
    )
    with run_progress(phases=1, iterations=0):  # the fit's epochs, as step lines
        study = learn_model(
            system,
            task,
            backend,
            options.model_choice(),
            options.train_settings(seed),
            data,
            EvalSettings(options.eval_states, options.eval_horizon),
            seed,
        )
    history = study.fit.history
    curves = history.rename(columns={"epoch": "step", "train_loss": "loss"})[
        ["step", "loss", "val_loss"]
    ]
    curves.insert(0, "phase", "fit")
    curves.insert(0, "iteration", 0)
    tables = {
        "curves": curves,
        "rollout_error": study.rollout_error,
        "component_error": study.component_error,
    }
    status = "diverged" if study.fit.status == "diverged" else "ok"
    return ExperimentResult(tables, study_metrics(study, options), status, study.fit.message)


@hookimpl
def phbench_experiments() -> list[ExperimentKind]:
    """This module's experiment kind (registered through the entry point ``fit``)."""
    return [kind_of(run_fit)]
