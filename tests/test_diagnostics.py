"""The diagnostics' fast paths, in this process: the shapes a sweep estimate counts, the
record of a killed calibration (its calibration replaced), a tiny store's policy scored
again, and the one-line refusals of arguments that cannot run. The diagnostics' whole runs
are in tests/test_benchmark_diagnostics.py (long tier)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml
from tiny_stores import build

import phbench.sweep.estimate as estimate_module
from benchmarks.diagnostics import (
    archive_reevaluation,
    kernel_profile,
    policy_floor,
    sweep_estimate,
)
from phbench.sweep.config import load_config
from phbench.sweep.estimate import Apart, Loop, ShapeEstimate, calibrate_shapes, shapes
from phbench.sweep.expand import expand


def eta_sweep(folder: Path, options: dict[str, object], seeds: int) -> Path:
    """A policy sweep file in ``folder``: torsional swing-up on torch float64, ``options``,
    eta in {1e-3, 1e-2} x ``seeds`` seeds (2 shapes)."""
    config = folder / "tiny-policy.yaml"
    config.write_text(
        yaml.safe_dump(
            {
                "name": "tiny-policy",
                "experiment": {"kind": "policy"},
                "base": {"system": {"name": "torsional"}, "task": "swingup",
                         "backend": {"name": "torch", "dtype": "float64"}, "options": options},
                "sweep": {"grid": {"base.options.eta": [1e-3, 1e-2]},
                          "seeds": list(range(seeds))},
            }
        )
    )  # fmt: skip
    return config


def test_calibrated_shapes_count_their_runs_unless_they_failed_or_died(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Three shapes of 2 runs: one calibrated ok (10 s a run), one failed, one whose process
    died; only the first counts in the sweep's durations, each named without its seed."""
    path = eta_sweep(tmp_path, {"controller": "pd_plus"}, seeds=2)
    config = yaml.safe_load(path.read_text())
    config["sweep"]["grid"]["base.options.eta"] = [1e-3, 1e-2, 1e-1]
    path.write_text(yaml.safe_dump(config))
    runs = expand(load_config(path), str(path))
    process = Apart(None, 0, 100.0, 1.0)
    outcomes = iter(
        [
            (ShapeEstimate(runs[0], 2, "ok", "", 4.0, (Loop(4, 4, 3.0),)), process),
            (ShapeEstimate(runs[2], 2, "failed", "boom", 1.0, ()), process),
            (None, Apart(None, -9, 2048.0, 12.0)),
        ]
    )
    monkeypatch.setattr(estimate_module, "calibrate_apart", lambda *args: next(outcomes))
    calibrations = list(calibrate_shapes(shapes(runs).values(), one_thread=False))
    assert [c.label for c in calibrations] == ["eta=0.001", "eta=0.01", "eta=0.1"]
    assert [c.runs for c in calibrations] == [2, 2, 2]
    assert [c.durations for c in calibrations] == [[4.0, 4.0], [], []]  # W + 0 skipped steps


def test_sweep_estimate_records_a_killed_shape_and_counts_it_in_no_total(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = eta_sweep(tmp_path, {"controller": "pd_plus"}, seeds=2)
    killed = Apart(None, -9, 2048.4, 12.3)
    monkeypatch.setattr(estimate_module, "calibrate_apart", lambda *args: (None, killed))
    sweep_estimate.main([str(config), "--where", "eta=0.01", "--out", str(tmp_path),
                         "--tag", "tiny", "--note", "a test"])  # fmt: skip
    [path] = tmp_path.glob("sweep-estimate-tiny-*.csv")
    with path.open() as handle:
        [row, total, _wall] = list(csv.DictReader(handle))
    assert (row["shape"], row["status"], row["peak_rss_mb"]) == (
        "eta=0.01", "killed (signal 9)", "2048"
    )  # fmt: skip
    assert (row["loops"], row["per_run_s"]) == ("died after 12 s", "")
    assert (int(total["runs"]), float(total["per_run_s"])) == (0, 0.0)
    notes = path.with_suffix(".md").read_text()
    assert "- command: `python -m benchmarks.diagnostics.sweep_estimate " in notes
    assert "1 of them selected by --where eta=0.01" in notes and "- a test\n" in notes


def test_sweep_estimate_refuses_a_where_that_selects_no_shape(tmp_path: Path) -> None:
    config = eta_sweep(tmp_path, {"controller": "pd_plus"}, seeds=1)
    with pytest.raises(SystemExit, match=r"^error: --where eta=5 selects no shape of "):
        sweep_estimate.main([str(config), "--where", "eta=5", "--out", str(tmp_path)])
    assert not list(tmp_path.glob("sweep-estimate-*"))


@pytest.mark.parametrize(
    ("config", "where", "refusal"),
    [
        ("configs/quick-simulate.yaml", ["mass=0.5", "task=swingup", "seed=0"],
         "error: the run must be a colearn run with paradigm learned"),
        ("configs/quick-colearn.yaml", ["controller=oes", "seed=0"],
         "error: backend torch: FLOPs are counted by XLA, use jax"),
    ],
)  # fmt: skip
def test_policy_floor_refuses_a_run_it_cannot_count_in_one_line(
    tmp_path: Path, config: str, where: list[str], refusal: str
) -> None:
    with pytest.raises(SystemExit) as refused:
        policy_floor.main([config, "--where", *where, "--out", str(tmp_path)])
    assert str(refused.value) == refusal


@pytest.mark.parametrize(
    ("arguments", "refusal"),
    [
        (["--problem", "run"], "error: --problem run needs --config CONFIG"),
        (["--batch", "1", "--shards", "2"], "error: --batch 1 cannot be split over --shards 2"),
        (["--problem", "run", "--config", "configs/quick-colearn.yaml", "--where", "seed=0"],
         "error: --where selects 2 runs of configs/quick-colearn.yaml, not 1"),
    ],
)  # fmt: skip
def test_kernel_profile_refuses_arguments_that_cannot_run_in_one_line(
    tmp_path: Path, arguments: list[str], refusal: str
) -> None:
    with pytest.raises(SystemExit) as refused:
        kernel_profile.main([*arguments, "--out", str(tmp_path)])
    assert str(refused.value) == refusal


def test_archive_reevaluation_scores_each_stored_policy_again(tmp_path: Path) -> None:
    """A tiny policy store's one run, rebuilt and evaluated as a run now evaluates it: its
    seed from the stored run, its stored and new scores side by side."""
    store = build("policy", tmp_path / "results")
    archive_reevaluation.main(["--folders", str(store), "--out", str(tmp_path)])
    [path] = tmp_path.glob("archive-reevaluation-*.csv")
    with path.open() as handle:
        [row] = list(csv.DictReader(handle))
    assert (row["folder"], row["controller"], row["seed"]) == (store.name, "oes", "0")
    assert row["variant"].startswith("paradigm=exact damping=")
    assert 0 <= float(row["success"]) <= 1 and float(row["effort_u2"]) > 0
    assert row["flagged"] in ("True", "False")
