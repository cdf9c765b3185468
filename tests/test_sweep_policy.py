"""The ``policy`` and ``colearn`` sweep kinds: option validation and a 2-run sweep."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from tiny_options import POLICY

import phbench.results as results
from phbench.errors import PhbenchError
from phbench.experiments.base import kind_names
from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.expand import expand
from phbench.sweep.runner import run_sweep

#: the shared toy policy (no certificate, no gain grid) as a pd_plus run of 3 test episodes
TINY = POLICY | {"controller": "pd_plus", "test": 3, "eval_horizon": 0.2}


def config(kind: str, **options: object) -> dict:
    return {
        "name": f"t-{kind}",
        "experiment": {"kind": kind},
        "base": {"system": {"name": "torsional"}, "task": "swingup", "options": TINY | options},
        "sweep": {"zip": [{"base.options.paradigm": ["exact", "perturbed"]}]},
    }


def test_kinds_are_builtin_and_options_are_validated() -> None:
    assert {"policy", "colearn"} <= set(kind_names())
    bad = parse_config(config("policy", horizon=0.21), "t.yaml")
    with pytest.raises(PhbenchError, match="horizon"):
        expand(bad, "t.yaml")
    unknown = parse_config(config("policy", rounds=2), "t.yaml")
    with pytest.raises(PhbenchError, match="rounds"):
        expand(unknown, "t.yaml")


@pytest.mark.long
def test_policy_sweep_of_two_runs_writes_episodes_and_runs(tmp_path: Path) -> None:
    parsed = parse_config(config("policy"), "t.yaml")
    report = run_sweep(parsed, "t.yaml", InProcess(), tmp_path, stream=io.StringIO())
    assert report.counts["ok"] == 2
    tables = results.load(report.folder)
    assert {"episodes", "runs", "curves", "model_error", "iterations"} <= set(tables)
    runs = tables["runs"]
    assert sorted(runs["experiment.options.paradigm"]) == ["exact", "perturbed"]
    assert {"metric.effort_u2", "metric.success_rate"} <= set(runs)
    assert len(tables["episodes"]) == 2 * TINY["test"]
    assert tables["curves"].groupby("run_id").size().tolist() == [TINY["iters"]] * 2
    exact = runs.set_index("experiment.options.paradigm").loc["exact", "run_id"]
    errors = tables["model_error"].set_index("run_id")
    assert (errors.loc[exact, "derivative_error"] == 0).all()
