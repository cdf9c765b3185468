"""The ``fit`` experiment kind: model learning as a sweepable run (one run of it is
``phbench fit-model``) whose model-error tables and metrics ``phbench report`` compares."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from tiny_options import FIT

from phbench.cli.main import main as phbench_main
from phbench.results import load
from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.runner import run_sweep


def test_a_fit_sweep_of_two_widths_and_two_seeds_is_compared_by_report(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    config = {
        "name": "fit-widths",
        "experiment": {"kind": "fit"},
        "base": {
            "system": {"name": "torsional"},
            "backend": {"name": "torch", "dtype": "float64"},
            "options": {**FIT, "mass_hidden": [4]},
        },
        "sweep": {"seeds": [0, 1], "grid": {"base.options.mass_hidden": [[4], [6]]}},
    }
    parsed = parse_config(config, "fit.yaml")
    run_sweep(parsed, "fit.yaml", InProcess(), tmp_path, stream=io.StringIO())
    tables = load(tmp_path / "fit-widths")
    runs = tables["runs"]
    assert runs["status"].tolist() == ["ok"] * 4
    assert {"curves", "rollout_error", "component_error"} <= set(tables)
    errors = tables["rollout_error"]
    assert errors.groupby("run_id")["t"].max().eq(0.5).all()
    first = errors[errors["t"] == 0.0]
    assert np.allclose(first["err_mean"], 0.0)  # both start from the same observed state
    final = errors[errors["t"] == 0.5].set_index("run_id")["err_mean"]
    assert np.allclose(runs.set_index("run_id")["metric.err_final"], final.loc[runs["run_id"]])
    assert set(tables["component_error"]["component"]) >= {"mass_inv", "grad_potential"}

    capsys.readouterr()
    folder = str(tmp_path / "fit-widths")
    assert phbench_main(["report", folder, "--by", "mass_hidden"]) == 0
    table = capsys.readouterr().out
    assert "err_final mean [95 % CI]" in table
    assert "| [4] | 2 | 2 |" in table and "| [6] | 2 | 2 |" in table


def test_a_metric_past_the_evaluated_horizon_is_absent() -> None:
    """err_1s of a 0.5 s evaluation is no metric (it was the 0.5 s value under another
    name); within the horizon it is Err at 1 s."""
    from types import SimpleNamespace

    import pandas as pd

    from phbench.experiments.fit import FitOptions, study_metrics

    def study(horizon: float) -> SimpleNamespace:
        times = np.round(np.arange(0.0, horizon + 1e-9, 0.01), 10)
        errors = pd.DataFrame({"t": times, "err_mean": times / 10, "plain_mean": times})
        fit = SimpleNamespace(best_val_loss=0.1, seconds=1.0)
        return SimpleNamespace(rollout_error=errors, fit=fit, component_error=pd.DataFrame())

    short = study_metrics(study(0.5), FitOptions.model_validate(FIT | {"eval_horizon": 0.5}))
    assert "err_1s" not in short and short["err_final"] == pytest.approx(0.05)
    assert short["err_step_horizon"] == pytest.approx(0.015)  # 0.15 s, within the horizon
    long = study_metrics(study(1.5), FitOptions.model_validate(FIT | {"eval_horizon": 1.5}))
    assert long["err_1s"] == pytest.approx(0.1) and long["err_final"] == pytest.approx(0.15)
