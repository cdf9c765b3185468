"""The experiment kinds' options: every option documented by its model, every solver option
reachable from YAML, and options added later leaving the run ids of archived runs alone."""

from __future__ import annotations

import copy
import io
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from phbench.errors import PhbenchError
from phbench.experiments.base import get_kind, kind_names
from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.expand import expand
from phbench.sweep.runner import run_sweep
from phbench.testing.sweep_run import TINY

POLICY: dict[str, Any] = {
    "name": "policy-options",
    "experiment": {"kind": "policy"},
    "base": {
        "system": {"name": "torsional"},
        "task": "swingup",
        "backend": {"name": "torch", "dtype": "float64"},
        "options": {key: value for key, value in TINY.items() if key != "gain_grid"}
        | {"controller": "oes", "certificate": False},
    },
}


def with_options(**options: Any) -> dict[str, Any]:
    config = copy.deepcopy(POLICY)
    config["base"]["options"] |= options
    return config


def only_run(config: dict[str, Any]) -> Any:
    [run] = expand(parse_config(config, "test.yaml"), "test.yaml")
    return run


@pytest.mark.parametrize("kind", kind_names())
def test_every_option_has_a_description(kind: str) -> None:
    fields = get_kind(kind).options.model_fields
    assert [name for name, field in fields.items() if not field.description] == []


@pytest.mark.parametrize("kind", ["policy", "colearn"])
def test_later_options_at_their_default_stay_out_of_the_spec(kind: str) -> None:
    later = get_kind(kind).options.LATER_OPTIONS
    models = {"model", "model_options"} if kind == "colearn" else set()
    optimizer = {"optimizer", "scalar_lr", "weight_decay"}
    solver = {"method", "rtol", "atol", "adjoint", "checkpoint_steps"}
    assert later == solver | {"robust_plants", "randomize"} | models | optimizer
    config = with_options()
    config["experiment"]["kind"] = kind
    plain = only_run(config)
    assert later.isdisjoint(plain.spec["experiment"]["options"])
    defaults = {  # the later options an rk4 oes run reads, written out at their default
        "method": "rk4",
        "adjoint": False,
        "robust_plants": 0,
        "randomize": False,
        "optimizer": "adam",
        "weight_decay": 1e-4,
    } | ({"model": "neural_ph", "model_options": {}} if models else {})
    config["base"]["options"] |= defaults
    assert only_run(config).run_id == plain.run_id  # the same run, written out or not
    unread = copy.deepcopy(config)
    unread["base"]["options"] |= {"rtol": 1e-7, "scalar_lr": 0.1}  # rk4; oes has no scalars
    with pytest.raises(PhbenchError, match=r"base\.options\.rtol: no run of this sweep reads it"):
        only_run(unread)
    config["base"]["options"]["method"] = "dopri5"
    changed = only_run(config)
    assert changed.spec["experiment"]["options"]["method"] == "dopri5"
    assert changed.run_id != plain.run_id


def test_solver_options_from_yaml_reach_the_training_rollouts(tmp_path: Path) -> None:
    config = with_options(method="dopri5", rtol=1e-5, atol=1e-7, adjoint=True)
    options = get_kind("policy").parse_options(only_run(config).spec)
    settings = options.policy_settings(seed=0)
    assert (settings.method, settings.rtol, settings.atol, settings.adjoint) == (
        "dopri5",
        1e-5,
        1e-7,
        True,
    )
    parsed = parse_config(config, "test.yaml")
    run_sweep(parsed, "test.yaml", InProcess(), tmp_path, stream=io.StringIO())
    runs = pd.read_parquet(next((tmp_path / "policy-options" / "runs").glob("*/runs.parquet")))
    assert runs["status"].tolist() == ["ok"], runs["error"].tolist()
    assert runs["experiment.options.method"].tolist() == ["dopri5"]
