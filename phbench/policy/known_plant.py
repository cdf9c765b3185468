"""Policy training on a known plant: the exact and perturbed paradigms.

The policy starts from phi_0 (``initial_policy``), is optimized on the known design plant
(``phi_step``: the true plant itself, or its perturbed copy of ``paradigms``) and is
evaluated on the TRUE plant (phase ``phi``, iteration 0, ``recorder.Recorder``). The
co-learning loop (``phbench.colearn.loop``) reuses ``initial_policy`` and ``phi_step`` on
its learned models, so every paradigm is trained and recorded the same way.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from phbench.backend import Backend
from phbench.controller import Controller
from phbench.core import PortHamiltonian
from phbench.policy.baselines import grid_for_run, grid_search
from phbench.policy.recorder import Recorder, RunResult
from phbench.policy.records import RecordSettings
from phbench.policy.training import (
    Checkpoint,
    PolicyObjective,
    PolicySettings,
    TrainingResult,
    train_policy,
)
from phbench.progress import Reporter
from phbench.seeds import stream
from phbench.system import System, Task


def initial_policy(
    controller: Controller,
    design: PortHamiltonian,
    task: Task,
    settings: PolicySettings,
    seed: int,
    gain_grid: bool,
) -> Any:
    """phi_0: ``init_params`` from ``seed``; controllers with ``gain_parameters`` then take
    the best point of the gain grid sized for the run (``phbench.policy.baselines``) on
    ``design`` when ``gain_grid``."""
    rng = np.random.default_rng(stream(seed, "controller_init"))
    params = controller.init_params(rng, design, task)
    if gain_grid and controller.gain_parameters:
        grid = grid_for_run(settings.iters, settings.batch)
        objective = PolicyObjective(controller, design, task, settings)
        params, _ = grid_search(objective, params, grid)
    return params


def iteration_settings(settings: PolicySettings, iteration: int) -> PolicySettings:
    """``settings`` whose batches come from the run seed's stream ``phi_step`` at index
    ``iteration``, so no two iterations (and no two seeds) train on the same states."""
    return replace(settings, seed=stream(settings.seed, "phi_step", iteration))


def phi_step(
    controller: Controller,
    design: PortHamiltonian,
    task: Task,
    settings: PolicySettings,
    params: Any,
    iteration: int,
    checkpoint: Checkpoint | None = None,
) -> TrainingResult:
    """Re-optimize the policy on ``design`` from ``params`` with the batches of
    ``iteration_settings(settings, iteration)``. ``checkpoint`` goes to ``train_policy``."""
    shifted = iteration_settings(settings, iteration)
    return train_policy(PolicyObjective(controller, design, task, shifted), params, checkpoint)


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
) -> RunResult:
    """The exact (``design_system`` = ``system``) or perturbed paradigm: train the policy
    on the known ``design_system``, evaluate it on the true ``system`` (phase ``phi``)."""
    plant = PortHamiltonian(system, backend)
    design = PortHamiltonian(design_system, backend)
    record = Recorder(controller, plant, task, records, report)
    phi = initial_policy(controller, design, task, policy, seed, gain_grid)
    trained = phi_step(
        controller, design, task, policy, phi, 0, record.checkpoint(0, "phi", design)
    )
    record(0, "phi", design, trained.params, trained.losses, trained.skipped, trained.dropped)
    return record.result(trained.params, None)
