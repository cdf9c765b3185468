"""Test-only experiment kinds (importable as ``sweep_kinds`` with tests/ on the path).

``probe`` is fast and deterministic: it draws ``rows`` numbers from the run's seed, can
sleep first (to be interrupted), and can fail or diverge on request. In a process whose
environment sets ``PROBE_DELAY_S`` it also sleeps that long first: a delay that is not part
of the spec, so that its tables equal those of the same runs without it.
"""

from __future__ import annotations

import os
import time
from typing import Any, Literal

import numpy as np
import pandas as pd
from pydantic import Field

from phbench import hookimpl
from phbench.experiments.base import (
    ExperimentKind,
    ExperimentOptions,
    ExperimentResult,
    experiment,
    kind_of,
)

DELAY_ENV = "PROBE_DELAY_S"


class ProbeOptions(ExperimentOptions):
    rows: int = Field(3, ge=1, description="numbers drawn")
    scale: float = Field(1.0, description="their scale")
    sleep: float = Field(0.0, ge=0, description="seconds to sleep first")
    outcome: Literal["ok", "fail", "diverge"] = Field("ok", description="how the run ends")


@experiment("probe", options=ProbeOptions)
def run_probe(spec: dict[str, Any]) -> ExperimentResult:
    """Draw ``rows`` scaled normals from the seed; fail or diverge on request."""
    options = ProbeOptions.model_validate(spec["experiment"]["options"])
    time.sleep(options.sleep + float(os.environ.get(DELAY_ENV, 0)))
    if options.outcome == "fail":
        raise RuntimeError("probe asked to fail")
    values = np.random.default_rng(spec["seed"]).normal(size=options.rows) * options.scale
    table = pd.DataFrame({"i": np.arange(options.rows), "x": values})
    metrics = {"mean_x": float(values.mean())}
    if options.outcome == "diverge":
        return ExperimentResult({"values": table}, metrics, "diverged", "probe diverged")
    return ExperimentResult({"values": table}, metrics)


@hookimpl
def phbench_experiments() -> list[ExperimentKind]:
    """This module's experiment kind (registered when a config names this module)."""
    return [kind_of(run_probe)]
