"""The records of a policy run, taken after every phase: what the sweep kinds store.

A run, whether it trains one policy on a known plant (``phbench.policy.known_plant``) or
co-learns a model and a policy (``phbench.colearn.loop``), is a sequence of phases. After
each one the ``Recorder`` scores the design model of that phase against the TRUE plant
(``records.model_error_rows``) and the current policy on the TRUE plant
(``records.evaluate_policy``), and keeps the phase's loss curve; during a policy
optimization its ``checkpoint`` callback scores the policy at the checkpoint steps. The
``RunResult`` holds the tables.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from phbench.controller import Controller
from phbench.core import PortHamiltonian
from phbench.policy.records import RecordSettings, evaluate_policy, model_error_rows, policy_of
from phbench.policy.training import Checkpoint
from phbench.progress import Reporter
from phbench.system import Task


@dataclass
class RunResult:
    """What a policy or co-learning run produced.

    Attributes:
        policy_params: the final controller parameters (numpy tree).
        model_params: the final learned-model parameters (None on a known plant).
        episodes: the final policy's test episodes on the true plant.
        iterations: one row per record: ``iteration``, ``phase``, ``loss`` (the phase's
            last training loss), ``seconds`` (cumulative wall time), ``plant_trajectories``
            (the true-plant trajectories the model had been fitted to so far: step-excited
            plus policy-excited; 0 on a known plant) and the policy summary on the true
            plant (``summarize``: effort_u2, ..., success_rate).
        model_error: one row per record, model and distribution (``step``, ``policy``):
            ``iteration``, ``phase``, ``model`` (``current``: the model of that phase; in
            phase ``final``: ``warmup`` and ``final``), ``distribution`` and
            ``records.MODEL_ERROR_COLUMNS``.
        curves: loss per step of every phase (``curve_rows``; ``skipped``: the policy
            steps with a non-finite loss or gradient, which changed nothing).
        convergence: the policy on the true plant at the checkpoints of every policy
            optimization (``PolicySettings.checkpoints``): ``iteration``, ``phase``,
            ``step`` and the ``summarize`` columns (at the evaluation step only, without
            the half-step check); empty without checkpoints.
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


class Recorder:
    """Collects the records of a run, one call per finished phase.

    Arguments:
        controller: the controller being trained.
        plant: the TRUE plant every record is taken on.
        task: target and initial-state distribution.
        settings: sizes of the records.
        report: called after each phase (``phbench.progress.Reporter``), or None.
    """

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
        skipped: Sequence[int] = (),
        dropped: Sequence[int] = (),
        plant_trajectories: int = 0,
        dropped_windows: int = 0,
    ) -> None:
        """Record the phase ``phase`` of outer iteration ``iteration``: the policy
        ``params`` designed on ``design``, the phase's loss ``curve``, the steps of it
        that were ``skipped``, the rows each step ``dropped`` (``TrainingResult``), the
        true-plant trajectories the design model was fitted to and the policy-excited
        windows left out of its data so far (blown up on the true plant)."""
        frame = curve_rows(iteration, phase, curve, skipped, dropped)
        self.curves.append(frame)
        taken = frame.loc[~frame["skipped"], "loss"]
        loss = float(taken.iloc[-1]) if len(taken) else float("nan")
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
        used = {"plant_trajectories": plant_trajectories, "dropped_windows": dropped_windows}
        self.iterations.append(key | {"loss": loss, "seconds": seconds} | used | summary)
        if self.report is not None:  # an empty curve: nothing was trained
            self.report(phase, iteration, None if frame.empty else loss)

    def checkpoint(self, iteration: int, phase: str, design: PortHamiltonian) -> Checkpoint:
        """The ``train_policy`` callback that scores the policy designed on ``design`` on
        the true plant at each checkpoint step (rows of ``convergence``)."""

        def score(step: int, params: Any) -> None:
            _, summary = evaluate_policy(
                self.controller,
                params,
                self.plant,
                design,
                self.task,
                self.settings,
                step_check=False,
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

    def result(self, policy: Any, model: Any, status: str = "ok", message: str = "") -> RunResult:
        """The tables recorded so far, with the final ``policy`` and ``model`` parameters."""
        return RunResult(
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


def curve_rows(
    iteration: int,
    phase: str,
    history: pd.DataFrame | list[float],
    skipped: Sequence[int] = (),
    dropped: Sequence[int] = (),
) -> pd.DataFrame:
    """Curve rows: ``iteration``, ``phase``, ``step``, ``loss``, ``val_loss``, ``skipped``,
    ``dropped_rows``.

    A fit's history gives one row per epoch (train and validation loss); a list of policy
    or joint losses one row per optimizer step (no validation loss). ``skipped``: the
    steps whose loss or gradient was not finite and that changed nothing; ``dropped``:
    per step, the training states left out for a non-finite gradient (``drop_rows`` of
    ``phbench.Optimizer``; none: 0).
    """
    if isinstance(history, pd.DataFrame):
        frame = pd.DataFrame(
            {
                "step": history["epoch"].to_numpy(int),
                "loss": history["train_loss"].to_numpy(float),
                "val_loss": history["val_loss"].to_numpy(float),
            }
        )
    else:
        frame = pd.DataFrame(
            {
                "step": np.arange(1, len(history) + 1),
                "loss": np.asarray(history, dtype=float),
                "val_loss": np.nan,
            }
        )
    frame["skipped"] = frame["step"].isin(list(skipped))
    frame["dropped_rows"] = np.asarray(dropped, dtype=int) if len(dropped) else 0
    frame.insert(0, "phase", phase)
    frame.insert(0, "iteration", iteration)
    return frame
