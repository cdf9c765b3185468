"""Robust evaluation and training over drawn plants, through a real sweep, report and plot.

A tiny policy sweep (torch float64) over ``randomize: [false, true]`` with 2 seeds and
``robust_plants: 12``: every run's policy is scored over the same 12 drawn plants, the
report compares the two trainings on them, and the robustness figure is drawn.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_report import sweep
from tiny_options import POLICY

import phbench.results as results
from phbench.cli.main import main
from phbench.errors import PhbenchError
from phbench.registry import default_registry
from phbench.report.data import load_results

PLANTS = 12


@pytest.fixture(scope="module")
def robust(tmp_path_factory: pytest.TempPathFactory) -> Path:
    options = POLICY | {"controller": "pd_plus", "robust_plants": PLANTS}
    config = {
        "name": "robust",
        "experiment": {"kind": "policy"},
        "base": {
            "system": {"name": "torsional"},
            "task": "swingup",
            "backend": {"name": "torch", "dtype": "float64"},
            "options": options,
        },
        "sweep": {"grid": {"base.options.randomize": [False, True]}, "seeds": [0, 1]},
    }
    return sweep(config, tmp_path_factory.mktemp("robust"))


def test_every_run_meets_the_same_drawn_plants_from_the_same_states(robust: Path) -> None:
    tables = results.load(robust)
    drawn = tables["robust_episodes"]
    system = default_registry().system("torsional")
    per_run = [frame.sort_values("episode") for _, frame in drawn.groupby("run_id")]
    assert len(per_run) == 4 and all(len(frame) == PLANTS for frame in per_run)
    columns = [f"plant_{key}" for key in system.parameters] + ["q0_1", "qdot0_1"]
    for frame in per_run[1:]:
        np.testing.assert_array_equal(frame[columns].to_numpy(), per_run[0][columns].to_numpy())
    for key, parameter in system.parameters.items():
        values = per_run[0][f"plant_{key}"]
        if parameter.has_distribution:
            assert values.between(parameter.low, parameter.high).all() and values.nunique() > 1
    assert len(tables["episodes"]) == 4 * POLICY["test"]  # the runs' own plant, apart


def test_report_and_plot_read_the_drawn_plants(robust: Path, tmp_path: Path) -> None:
    runs = load_results(robust).runs
    assert set(runs["experiment.options.randomize"]) == {False, True}  # default filled in
    out = tmp_path / "report"
    arguments = ["report", str(robust), "--plants", "drawn", "--out", str(out)]
    assert main([*arguments, "--compare", "randomize=True,False", "--format", "csv"]) == 0
    compared = pd.read_csv(out / "compare.csv")
    assert compared["metric"].str.contains("effort").any()
    assert (compared["seeds"] == 2).all()  # both paired seeds, every metric
    assert main(["plot", str(robust), "--kind", "robustness", "--out", str(tmp_path)]) == 0
    [entry] = json.loads((tmp_path / "figures.json").read_text())
    assert entry["kind"] == "robustness" and (tmp_path / entry["png"]).is_file()
    assert f"over {PLANTS} plants" in entry["caption"]
    plain = load_results(robust)
    del plain.tables["robust_episodes"]
    with pytest.raises(PhbenchError, match="option robust_plants"):
        plain.on_plants("drawn")


def test_phbench_robust_rescores_a_stored_run_exactly(
    robust: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``phbench robust --force`` rebuilds each run from the store and gives the table the run
    wrote itself, to the bit."""
    before = results.load(robust)["robust_episodes"].sort_values(["run_id", "episode"])
    assert main(["robust", str(robust), "--plants", str(PLANTS), "--force"]) == 0
    assert capsys.readouterr().out.count(f"  {PLANTS}  ") == 4
    after = results.load(robust)["robust_episodes"].sort_values(["run_id", "episode"])
    assert before.reset_index(drop=True).equals(after.reset_index(drop=True))
