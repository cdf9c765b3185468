"""Co-learning and fitting over any model plugin (``model:``): the neural policy trains on
every model class, a controller that needs a pH structure refuses a model without it at
validate time, and the default model keeps the run ids of runs made before models were
plugins."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from tiny_options import COLEARN

from phbench.cli.main import main as phbench_main
from phbench.results import load
from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.expand import expand
from phbench.sweep.runner import run_sweep

#: the shared toy co-learning run with a warm-up of 4 states, 4 test episodes
TINY_COLEARN = COLEARN | {"warmup_states": 4, "test": 4}


def colearn_config(name: str, options: dict, grid: dict) -> dict:
    return {
        "name": name,
        "experiment": {"kind": "colearn"},
        "base": {
            "system": {"name": "torsional"},
            "task": "swingup",
            "backend": {"name": "torch", "dtype": "float64"},
            "options": {**TINY_COLEARN, **options},
        },
        "sweep": {"seeds": [0], "grid": grid},
    }


def test_the_neural_policy_colearns_on_every_model_class(tmp_path: Path) -> None:
    config = colearn_config(
        "models", {"controller": "neural"}, {"base.options.model": ["neural_ode", "hnn"]}
    )
    run_sweep(parse_config(config, "m.yaml"), "m.yaml", InProcess(), tmp_path, io.StringIO())
    tables = load(tmp_path / "models")
    runs = tables["runs"]
    assert runs["status"].tolist() == ["ok", "ok"]
    assert sorted(runs["experiment.options.model"]) == ["hnn", "neural_ode"]
    errors = tables["model_error"]
    assert np.isfinite(errors["derivative_error"]).all()
    # the warm-up and the final model of each run are scored on the same closed-loop data
    assert {"warmup", "final"} <= set(errors["model"])
    assert set(tables["episodes"].groupby("run_id").size()) == {TINY_COLEARN["test"]}
    # no pH components to compare for models without them
    assert "model_components" not in tables


def write(tmp_path: Path, config: dict) -> str:
    path = tmp_path / f"{config['name']}.yaml"
    path.write_text(yaml.safe_dump(config))
    return str(path)


@pytest.mark.parametrize(
    ("controller", "model", "structure"),
    [("oes", "neural_ode", "vector_field"), ("pd_plus", "hnn", "hamiltonian")],
)
def test_validate_refuses_a_controller_on_a_model_without_its_structure(
    tmp_path: Path, capsys: pytest.CaptureFixture, controller: str, model: str, structure: str
) -> None:
    config = colearn_config("refused", {"controller": controller}, {"base.options.model": [model]})
    path = write(tmp_path, config)
    assert phbench_main(["validate", path]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"error: {path}: sweep.grid.base.options.model: model {model!r}: controller "
        f"{controller!r} needs a port_hamiltonian design model, got a {structure} one"
    ]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"model": "lagrangian"}, "base.options.model: unknown model 'lagrangian' (known: "),
        (
            {"model": "neural_ode", "model_options": {"damping": "state"}},
            "base.options.model_options: 'damping': not a setting of model 'neural_ode'",
        ),
    ],
)
def test_validate_names_an_unknown_model_or_setting(
    tmp_path: Path, capsys: pytest.CaptureFixture, options: dict, message: str
) -> None:
    config = colearn_config("bad", {"controller": "neural", **options}, {})
    del config["sweep"]["grid"]
    path = write(tmp_path, config)
    assert phbench_main(["validate", path]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"error: {path}: {message}")


def test_the_default_model_keeps_the_run_ids_of_earlier_runs() -> None:
    """``model`` and ``model_options`` at their default stay out of the spec: a config that
    names the default model has the run ids it had before models were plugins."""
    plain = colearn_config("ids", {"controller": "oes"}, {})
    named = colearn_config("ids", {"controller": "oes", "model": "neural_ph"}, {})
    other = colearn_config("ids", {"controller": "neural", "model": "neural_ode"}, {})
    configs = (plain, named, other)
    for config in configs:
        del config["sweep"]["grid"]
    ids = [expand(parse_config(config, "c.yaml"), "c.yaml")[0].run_id for config in configs]
    assert ids[0] == ids[1] != ids[2]


def test_a_fit_of_a_vector_field_model_scores_its_rollouts_without_components(
    tmp_path: Path,
) -> None:
    config = {
        "name": "fit-ode",
        "experiment": {"kind": "fit"},
        "base": {
            "system": {"name": "planar"},
            "backend": {"name": "torch", "dtype": "float64"},
            "options": {
                "model": "neural_ode",
                "model_options": {"hidden": [8]},
                "trajectories": 2,
                "epochs": 2,
                "batch_size": 16,
                "eval_states": 3,
                "eval_horizon": 0.5,
            },
        },
        "sweep": {"seeds": [0]},
    }
    run_sweep(parse_config(config, "f.yaml"), "f.yaml", InProcess(), tmp_path, io.StringIO())
    tables = load(tmp_path / "fit-ode")
    assert tables["runs"]["status"].tolist() == ["ok"]
    assert np.isfinite(tables["runs"]["metric.err_final"]).all()
    assert "metric.mass_inv_error" not in tables["runs"]
    assert len(tables.get("component_error", [])) == 0


def test_a_pH_architecture_option_on_another_model_is_named_in_one_line(
    capsys: pytest.CaptureFixture,
) -> None:
    args = ["fit-model", "planar", "--model", "neural_ode", "--mass_hidden", "8"]
    assert phbench_main(args) == 2
    assert capsys.readouterr().err.splitlines() == [
        "error: phbench fit-model: --mass_hidden: 'mass_hidden': not a setting of model "
        "'neural_ode' (its settings: hidden, activation, coordinate_scale)"
    ]


def test_a_folder_of_default_model_runs_still_groups_by_model() -> None:
    """``model`` is left out of a run's spec at its default (so older run ids hold); the
    report still reads the column, as the default, when no run of the folder names it."""
    from phbench.report.data import later_defaults

    runs = pd.DataFrame({"run_id": ["a", "b"], "experiment.kind": ["colearn"] * 2, "seed": [0, 1]})
    filled = later_defaults(runs)
    assert list(filled["experiment.options.model"]) == ["neural_ph", "neural_ph"]
    assert "experiment.options.model_options" not in filled  # not a scalar default
