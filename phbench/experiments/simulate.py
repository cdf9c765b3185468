"""The ``simulate`` experiment kind: constant-input rollouts and their energy drift.

Each run draws ``batch`` initial states from the task (seeded by the run's seed), rolls the
system out under the constant input ``u`` and returns an ``episodes`` table (one row per
initial state: H(0), H(T), the largest energy change over the horizon, absolute and
relative to the largest |H| the trajectory reaches, and the final state) and, with
``trajectories: true``, the full trajectory table. With ``plants: sampled`` every initial
state runs on its own plant drawn from the system's distribution, all in one batched call
(``phbench.programs.plant_batch``). A non-finite state or an energy beyond
``divergence_threshold`` marks the run ``diverged``.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pandas as pd
from pydantic import Field, model_validator

from phbench._hookspecs import hookimpl
from phbench.backend import time_grid
from phbench.errors import PhbenchError
from phbench.experiments.base import (
    ExperimentKind,
    ExperimentOptions,
    ExperimentResult,
    experiment,
    kind_of,
    resolve,
)
from phbench.seeds import stream


class SimulateOptions(ExperimentOptions):
    """Options of ``simulate`` (``base.options`` of a sweep config)."""

    batch: int = Field(4, ge=1, description="initial states per run")
    horizon: float = Field(5.0, gt=0, description="T in s")
    dt: float = Field(0.01, gt=0, description="step and output interval in s")
    method: Literal["rk4", "dopri5"] = Field(
        "rk4", description="solver (dopri5: adaptive, rtol 1e-7, atol 1e-9)"
    )
    u: float = Field(0.0, allow_inf_nan=False, description="constant input on every channel")
    trajectories: bool = Field(False, description="also return the trajectory table")
    divergence_threshold: float = Field(1e6, gt=0, description="|H| beyond it: diverged")
    plants: Literal["run", "sampled"] = Field(
        "run",
        description=(
            "run: every initial state on the run's plant; sampled: initial state b on its "
            "own plant, every parameter with a declared distribution drawn from it (seeded "
            "by the run's seed), the others at the run's values, all in one batched call; "
            "the episodes table gets a column plant_NAME per parameter"
        ),
    )

    LATER_OPTIONS = frozenset({"plants"})

    @model_validator(mode="after")
    def _whole_steps(self) -> SimulateOptions:
        try:
            time_grid(self.horizon, self.dt)
        except PhbenchError as error:
            raise ValueError(f"horizon: {error}") from None
        return self


def episode_table(trajectories: pd.DataFrame, n: int) -> pd.DataFrame:
    """One row per trajectory: H0, HT, max_t |H(t) - H(0)| (``max_abs_energy_change``, J)
    and ``energy_drift`` = max_t |H(t) - H(0)| / max_t |H(t)|, max |H|, whether every H is
    finite, and the final state. The drift is relative to the largest energy the trajectory
    reaches, a scale that does not vanish with H(0) (a state at rest near H = 0 pushed by a
    constant input gains energy: relative to |H(0)| that read as a drift of 44.6), so it
    lies in [0, 2] and reads as the contract kit's ``energy_conservation`` ratio.

    ``trajectories`` is ``phbench.simulate.trajectory_table``'s: sorted by trajectory, then
    t, the same times for every trajectory.
    """
    ids = trajectories["trajectory"].to_numpy()
    batch = len(np.unique(ids))
    energy = trajectories["H"].to_numpy(dtype=float).reshape(batch, -1)
    change = np.abs(energy - energy[:, :1]).max(axis=1)
    largest = np.abs(energy).max(axis=1)
    table = pd.DataFrame(
        {
            "trajectory": ids.reshape(batch, -1)[:, 0],
            "H0": energy[:, 0],
            "HT": energy[:, -1],
            "max_abs_energy_change": change,
            "energy_drift": change / np.clip(largest, 1e-12, None),
            "max_abs_H": largest,
            "finite": np.isfinite(energy).all(axis=1),
        }
    )
    for name in [f"q{i + 1}" for i in range(n)] + [f"p{i + 1}" for i in range(n)]:
        table[f"final_{name}"] = trajectories[name].to_numpy().reshape(batch, -1)[:, -1]
    return table


# version 2: energy_drift relative to max |H(t)|, not |H(0)|
@experiment("simulate", options=SimulateOptions, version="2", command="simulate")
def run_simulate(spec: dict[str, Any]) -> ExperimentResult:
    """Constant-input rollouts from the task's initial states; energy drift per episode."""
    from phbench.core import PortHamiltonian
    from phbench.programs import plant_batch
    from phbench.simulate import constant_input_rollout, sample_initial_states, trajectory_table

    options = SimulateOptions.model_validate(spec["experiment"]["options"])
    system, task, backend = resolve(spec)
    if options.plants == "sampled":
        rng = np.random.default_rng(stream(spec["seed"], "plant_batch"))
        draws = [system.sample_plant(rng) for _ in range(options.batch)]
        system = plant_batch(system, draws, backend)
    ph = PortHamiltonian(system, backend)
    ts = time_grid(options.horizon, options.dt)
    z0 = sample_initial_states(ph, task, options.batch, spec["seed"])
    u = backend.asarray(np.full((options.batch, system.m), options.u))
    with backend.no_graph():
        traj = constant_input_rollout(ph, ts, method=options.method)(z0, u)
        table = trajectory_table(ph, ts, traj, u)
    episodes = episode_table(table, system.n)
    if options.plants == "sampled":
        for key, value in system.values.items():
            episodes[f"plant_{key}"] = backend.to_numpy(value)

    blown = ~episodes["finite"] | (episodes["max_abs_H"] > options.divergence_threshold)
    metrics = {
        "max_energy_drift": float(episodes["energy_drift"].max()),
        "mean_energy_drift": float(episodes["energy_drift"].mean()),
        "mean_HT": float(episodes["HT"].mean()),
    }
    tables = {"episodes": episodes}
    if options.trajectories:
        tables["trajectories"] = table
    if blown.any():
        which = ", ".join(str(k) for k in episodes["trajectory"][blown])
        message = f"trajectories {which}: non-finite or |H| > {options.divergence_threshold:g}"
        return ExperimentResult(tables, metrics, "diverged", message)
    return ExperimentResult(tables, metrics)


@hookimpl
def phbench_experiments() -> list[ExperimentKind]:
    """This module's experiment kind (registered through the entry point ``simulate``)."""
    return [kind_of(run_simulate)]
