"""Smoke tests of the diagnostics and scale benchmarks at tiny sizes (no wall-clock
thresholds); each runs as a child interpreter, so the module is in the ``long`` tier."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from benchmark_runs import run_module
from test_diagnostics import eta_sweep

pytestmark = pytest.mark.long


def test_kernel_profile_accounts_for_the_step(tmp_path: Path) -> None:
    """The profile's rows, the ``(rest)`` row of the kinds below the threshold included,
    share out all kernel time, and a step of the peer problem runs matmuls (XLA's ``dot``
    or YNNPACK's ``ynn_fusion``) among its kernels."""
    pytest.importorskip("jax")
    run_module(
        "benchmarks.diagnostics.kernel_profile",
        *("--problem", "peer", "--batch", "4", "--shards", "1", "--steps", "1"),
        *("--min-share", "0.02", "--out", str(tmp_path)),
    )
    [table] = tmp_path.glob("kernel-profile-peer-*.csv")
    with table.open() as handle:
        rows = list(csv.DictReader(handle))
    assert rows[-1]["kind"] == "(rest)"
    assert all(float(row["share"]) >= 0.02 for row in rows[:-1])
    assert abs(sum(float(row["share"]) for row in rows) - 1.0) < 1e-9
    assert {"dot", "ynn_fusion"} & {row["kind"] for row in rows}
    assert all(float(row["per_step"]) > 0 and float(row["us_each"]) >= 0 for row in rows)
    assert "cores busy on average" in table.with_suffix(".md").read_text()


def test_kernel_profile_of_a_run_profiles_that_run_s_policy_step(tmp_path: Path) -> None:
    config = jax_colearn_config(tmp_path)
    run_module("benchmarks.diagnostics.kernel_profile", "--problem", "run", "--config", str(config),
               "--where", "controller=oes", "seed=0", "--horizon", "0.1", "--steps", "1",
               "--gradient", "backprop", "--out", str(tmp_path))  # fmt: skip
    [table] = tmp_path.glob("kernel-profile-run-*.csv")
    with table.open() as handle:
        rows = list(csv.DictReader(handle))
    assert abs(sum(float(row["share"]) for row in rows) - 1.0) < 1e-9
    assert {row["problem"] for row in rows} == {"run"}
    notes = table.with_suffix(".md").read_text()
    assert f"of `{config}`" in notes and "horizon 0.1 s" in notes


def test_soak_kills_and_restarts_the_sweep_and_checks_the_store(tmp_path: Path) -> None:
    """The first life is killed after 2 x U(0.5, 1.5) s (2.7 s for seed 0), while the 60
    runs take several times that from a cold start: with 12 runs, an idle 2-core machine
    could finish the sweep before its first kill, and the test would see no kill."""
    run_module("benchmarks.soak", "--runs", "60", "--kill-every", "2", "--max-lives", "2",
               "--out", str(tmp_path))  # fmt: skip
    [path] = tmp_path.glob("soak-*.csv")
    with path.open() as handle:
        [row] = list(csv.DictReader(handle))
    assert (row["runs"], row["stored"]) == ("60", "60") and int(row["kills"]) >= 1
    assert row["lost"] == row["duplicated"] == row["damaged"] == row["orphans_left"] == "0"


def test_store_scale_times_every_store_size_both_ways(tmp_path: Path) -> None:
    run_module("benchmarks.store_scale", "--sizes", "4,8", "--seed-runs", "2",
               "--out", str(tmp_path))  # fmt: skip
    [path] = tmp_path.glob("store-scale-*.csv")
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    assert [row["runs"] for row in rows] == ["4", "8"]
    for row in rows:
        for column in ("summary_s", "compact_s", "summary_compacted_s", "command_s"):
            assert float(row[column]) > 0, column
        assert float(row["speedup"]) > 0


def test_run_profile_lists_where_one_run_spends_its_time(tmp_path: Path) -> None:
    run_module("benchmarks.diagnostics.run_profile", "configs/quick-simulate.yaml",
               "--where", "mass=0.5", "task=swingup", "seed=0", "--out", str(tmp_path))  # fmt: skip
    [path] = tmp_path.glob("run-profile-*.csv")
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    functions = [row["function"] for row in rows]
    assert any("sweep/worker.py" in function and "compute" in function for function in functions)
    assert all(0 < float(row["share"]) <= 1.01 for row in rows)
    assert float(rows[0]["cumulative_s"]) == max(float(row["cumulative_s"]) for row in rows)


def jax_colearn_config(folder: Path) -> Path:
    """configs/quick-colearn.yaml on jax in float32, written into ``folder``."""
    config = folder / "tiny-colearn.yaml"
    text = Path("configs/quick-colearn.yaml").read_text().replace("name: torch", "name: jax")
    config.write_text(text.replace("dtype: float64", "dtype: float32"))
    return config


def test_run_phases_times_every_loop_and_the_compilations(tmp_path: Path) -> None:
    config = jax_colearn_config(tmp_path)
    run_module("benchmarks.diagnostics.run_phases", str(config),
               "--where", "controller=pd_plus", "seed=0", "--out", str(tmp_path))  # fmt: skip
    [path] = tmp_path.glob("run-phases-*.csv")
    with path.open() as handle:
        rows = {row["loop"]: row for row in csv.DictReader(handle)}
    loops = [row for name, row in rows.items() if name.isdigit()]
    assert [int(row["steps"]) for row in loops] == [10, 5, 10]  # warm-up fit, theta, phi
    assert all(float(row["per_step_s"]) > 0 for row in loops)
    assert int(rows["compile"]["steps"]) > 0 and float(rows["compile"]["full_s"]) > 0
    assert float(rows["estimate"]["full_s"]) >= float(rows["calibration"]["full_s"])


def test_run_losses_keeps_every_loop_s_losses_and_names_its_first_non_finite_step(
    tmp_path: Path,
) -> None:
    run_module("benchmarks.diagnostics.run_losses", "configs/quick-colearn.yaml",
               *("--where", "controller=pd_plus", "seed=0", "--every", "5"),
               "--out", str(tmp_path))  # fmt: skip
    [path] = tmp_path.glob("run-losses-*.csv")
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    steps = [(int(row["loop"]), int(row["step"])) for row in rows]
    assert steps == [(0, 1), (0, 5), (0, 10), (1, 1), (1, 5), (2, 1), (2, 5), (2, 10)]
    assert all(float(row["running_min"]) <= float(row["loss"]) for row in rows)
    notes = path.with_suffix(".md").read_text()
    assert "status ok" in notes and "loop 2: 10 steps" in notes
    assert "first non-finite step none" in notes


def test_policy_floor_counts_the_run_s_policy_steps_at_the_machine_rate(tmp_path: Path) -> None:
    config = jax_colearn_config(tmp_path)
    run_module("benchmarks.diagnostics.policy_floor", str(config), "--where", "controller=oes",
               "seed=0", "--steps", "1", "--batches", "4", "8", "--out", str(tmp_path))  # fmt: skip
    [path] = tmp_path.glob("policy-floor-*.csv")
    with path.open() as handle:
        small, row = list(csv.DictReader(handle))
    assert (int(small["batch"]), int(row["batch"])) == (4, 8)
    assert float(small["gflop"]) < float(row["gflop"])  # the same step on fewer states
    median, batch = float(row["median_step_s"]), int(row["batch"])
    assert float(row["per_state_ms"]) == pytest.approx(1e3 * median / batch, rel=1e-2, abs=1e-3)
    gflop, peak, bound = (float(row[key]) for key in ("gflop", "peak_gflops", "bound_s"))
    assert gflop > 0 and peak > 0 and bound == pytest.approx(gflop / peak, rel=1e-2, abs=1e-4)
    assert int(row["steps"]) == 10  # 1 outer iteration x 10 policy steps
    assert float(row["floor_s"]) == pytest.approx(10 * bound, rel=1e-2, abs=0.1)
    assert float(row["median_step_s"]) > 0 and float(row["ratio"]) > 0


def test_sweep_estimate_records_every_shape_and_the_sweep_s_totals(tmp_path: Path) -> None:
    options = {"controller": "pd_plus", "iters": 9, "batch": 4, "horizon": 0.2, "test": 4,
               "eval_horizon": 0.4, "certificate": False}  # fmt: skip
    config = eta_sweep(tmp_path, options, seeds=3)
    run_module(
        "benchmarks.diagnostics.sweep_estimate",
        str(config),
        "--workers",
        "2",
        "--out",
        str(tmp_path),
    )
    [path] = tmp_path.glob("sweep-estimate-*.csv")
    with path.open() as handle:
        *shapes, total, wall = list(csv.DictReader(handle))
    assert [row["shape"] for row in shapes] == ["eta=0.001", "eta=0.01"]
    for row in shapes:
        assert row["status"] == "ok" and int(row["runs"]) == 3
        assert float(row["peak_rss_mb"]) > 0  # the calibration's own process
        steps = [loop.split("x")[0] for loop in row["loops"].split()]
        assert "9" in steps  # the policy optimization, cut short and counted whole
        assert float(row["per_run_s"]) == pytest.approx(
            float(row["loops_s"]) + float(row["rest_s"]), abs=0.11
        )
    assert (total["shape"], int(total["runs"])) == ("total", 6)
    assert float(total["per_run_s"]) == pytest.approx(
        3 * sum(float(row["per_run_s"]) for row in shapes), abs=0.3
    )
    assert wall["shape"] == "wall at 2 workers"
    assert float(total["per_run_s"]) / 2 <= float(wall["per_run_s"]) + 0.1
    assert float(wall["per_run_s"]) < float(total["per_run_s"])
