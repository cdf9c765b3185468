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
