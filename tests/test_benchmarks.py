"""Smoke tests of the benchmarks at tiny sizes (no wall-clock thresholds).

The benchmark runs in a subprocess, as ``python -m benchmarks.rollout_throughput``, so that
its thread settings and JAX's 64-bit flag do not leak into the other tests. The benchmarks
are whole tools run end to end (each one a child interpreter that imports and compiles
everything again), so the module is in the ``long`` tier: ``make test-long`` and CI.
"""

from __future__ import annotations

import csv
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from benchmarks.roofline import PRODUCTS, multiply

pytestmark = pytest.mark.long
REPO = Path(__file__).resolve().parents[1]
EXPECTED_COLUMNS = [
    "date",
    "host",
    "cpu",
    "cores",
    "load_1m",
    "python",
    "phbench",
    "numpy",
    "torch",
    "torchdiffeq",
    "jax",
    "jaxlib",
    "diffrax",
    "torch_threads",
    "backend",
    "device",
    "dtype",
    "system",
    "method",
    "dt",
    "batch",
    "steps",
    "repeats",
    "median_s",
    "min_s",
    "max_s",
    "state_steps_per_s",
    "compile_s",
]


def available_backends() -> list[str]:
    return ["torch"] + (["jax"] if importlib.util.find_spec("jax") else [])


def run_benchmark(out: Path, backends: list[str]) -> None:
    command = [
        sys.executable,
        "-m",
        "benchmarks.rollout_throughput",
        *("--batches", "3", "--repeats", "2", "--horizon", "0.05", "--dt", "0.01"),
        *("--systems", "planar", "--backends", *backends, "--out", str(out)),
    ]
    subprocess.run(command, cwd=REPO, check=True, capture_output=True, text=True, timeout=300)


def test_rollout_benchmark_writes_csv_and_markdown(tmp_path: Path) -> None:
    backends = available_backends()
    run_benchmark(tmp_path, backends)
    (csv_path,) = tmp_path.glob("rollout-*.csv")
    assert csv_path.with_suffix(".md").is_file()
    with csv_path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        rows = list(reader)
    assert reader.fieldnames == EXPECTED_COLUMNS
    assert {(row["backend"], row["dtype"]) for row in rows} == {
        (backend, dtype) for backend in backends for dtype in ("float32", "float64")
    }
    for row in rows:
        assert (row["system"], row["batch"], row["steps"], row["repeats"]) == (
            "planar",
            "3",
            "5",
            "2",
        )
        assert row["torch_threads"] == "1"
        assert float(row["min_s"]) <= float(row["median_s"]) <= float(row["max_s"])
        assert float(row["state_steps_per_s"]) > 0
        assert (row["compile_s"] != "") == (row["backend"] == "jax")


def run_module(module: str, *arguments: str) -> None:
    """``python -m module arguments`` from the repository root; it must exit 0."""
    command = [sys.executable, "-m", module, *arguments]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr


def test_policy_training_benchmark_writes_rows_and_the_dense_grid_check(tmp_path: Path) -> None:
    run_module(
        "benchmarks.policy_training",
        *("--backend", "torch", "--controllers", "oes", "pd_plus", "--etas", "1e-2"),
        *("--batch", "2", "--horizon", "0.1", "--iters-net", "1", "--iters-gain", "1"),
        *("--test", "3", "--dense-grid", "2", "--out", str(tmp_path)),
    )
    [table] = tmp_path.glob("policy-training-*.csv")
    with table.open() as handle:
        rows = {(row["controller"], row["eta"]): row for row in csv.DictReader(handle)}
    assert set(rows) == {("oes", "0.01"), ("pd_plus", "0.01"), ("pd_plus", "")}
    dense = rows["pd_plus", "0.01"]
    assert dense["dense_points"] == "8" and float(dense["dense_best_cost"]) > 0
    assert rows["oes", "0.01"]["dense_points"] == ""  # networks get no gain grid
    assert "dense grid (pd_plus, eta 0.01): 8 points" in table.with_suffix(".md").read_text()


def test_certificate_benchmark_writes_one_row_per_system_and_scale(tmp_path: Path) -> None:
    run_module(
        "benchmarks.certificates",
        *("--systems", "torsional", "--scales", "0", "1", "--iters", "1", "--batch", "2"),
        *("--horizon", "0.1", "--test", "3", "--no-grid", "--backend", "torch"),
        *("--out", str(tmp_path)),
    )
    [table] = tmp_path.glob("certificates-*.csv")
    with table.open() as handle:
        rows = {row["scale"]: row for row in csv.DictReader(handle)}
    assert set(rows) == {"0.0", "1.0"}
    assert abs(float(rows["0.0"]["xi"])) < 1e-9 < float(rows["1.0"]["xi"])
    assert float(rows["1.0"]["bound"]) > float(rows["0.0"]["bound"]) > 0


def test_roofline_writes_rates_and_xla_counts_a_matmul(tmp_path: Path) -> None:
    run_module(
        "benchmarks.roofline",
        *("--batches", "8", "--repeats", "2", "--threads", "1", "--out", str(tmp_path)),
    )
    [table] = tmp_path.glob("roofline-*.csv")
    with table.open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == len(available_backends()) * 2 * 3 * 4  # libraries, dtypes, products, layers
    assert {row["product"] for row in rows} == set(PRODUCTS)
    assert all(float(row["gflops"]) > 0 for row in rows)
    if importlib.util.find_spec("jax"):
        import numpy as np

        from benchmarks.roofline import xla_flops

        a, b = np.ones((8, 300), np.float32), np.ones((300, 50), np.float32)
        assert xla_flops(lambda x, y: x @ y, a, b) == 2 * 8 * 300 * 50


@pytest.mark.parametrize("product", list(PRODUCTS))
def test_roofline_products_are_the_layer_s_training_products(product: str) -> None:
    """forward x W, input-gradient dy W^T, weight-gradient x^T dy, on numpy operands of the
    shapes ``PRODUCTS`` gives for B = 5 and a (3, 2) layer; each is 2 B k n FLOPs."""
    import numpy as np

    rng = np.random.default_rng(0)
    batch, k, n = 5, 3, 2
    x, w, dy = rng.normal(size=(batch, k)), rng.normal(size=(k, n)), rng.normal(size=(batch, n))
    operands = {"forward": (x, w), "input-gradient": (dy, w), "weight-gradient": (x, dy)}
    expected = {"forward": x @ w, "input-gradient": dy @ w.T, "weight-gradient": x.T @ dy}
    left, right = operands[product]
    shapes = PRODUCTS[product].left_shape(batch, k, n), PRODUCTS[product].right_shape(batch, k, n)
    assert shapes == (left.shape, right.shape)
    np.testing.assert_allclose(multiply(product, left, right), expected[product])


def test_solver_steps_are_all_counted() -> None:
    """XLA counts a loop body once: the unrolled rk4 is counted step by step, and the
    extrapolation from 1 and 2 steps gives the count of 5; the unrolled steps are the
    solver's own arithmetic."""
    pytest.importorskip("jax")
    import numpy as np

    from benchmarks.roofline import steps_costs, unrolled_odeint, xla_costs
    from phbench import default_registry

    backend = default_registry().backend("jax", dtype="float64")
    w = backend.asarray(np.random.default_rng(0).normal(size=(4, 4)) / 2)
    z0 = backend.asarray(np.ones((3, 4)))

    def field(t, z, w):  # type: ignore[no-untyped-def]
        return backend.xp.tanh(z @ w) * (1.0 + t)

    def final(steps: int):  # type: ignore[no-untyped-def]
        ts = np.linspace(0.0, 0.1 * steps, steps + 1)
        return lambda w, z0: backend.odeint(field, z0, ts, args=w)[-1].sum()

    looped = backend.to_numpy(final(5)(w, z0))
    with unrolled_odeint(backend):
        assert abs(float(final(5)(w, z0)) - float(looped)) < 1e-12
        counts = {steps: xla_costs(final(steps), w, z0) for steps in (1, 2, 5)}
    assert counts[2]["flops"] > counts[1]["flops"]
    assert steps_costs(counts.__getitem__, 5) == counts[5]
    looped_flops = xla_costs(final(5), w, z0)["flops"]
    assert looped_flops < counts[5]["flops"]  # the solver's loop: its body counted once


def test_peer_problem_is_the_same_loss_on_both_backends(tmp_path: Path) -> None:
    run_module(
        "benchmarks.peer_problem",
        *("--implementations", "phbench-jax", "phbench-torch", "--gradients", "backprop"),
        *("--torch-threads", "1", "--batch", "4", "--steps", "1", "--shards", "1"),
        *("--out", str(tmp_path)),
    )
    [table] = tmp_path.glob("peer-problem-*.csv")
    with table.open() as handle:
        jax_row, torch_row = list(csv.DictReader(handle))
    assert (jax_row["implementation"], torch_row["implementation"]) == (
        "phbench-jax",
        "phbench-torch",
    )
    # same networks, same initial states, same rk4: the first losses agree (float32)
    first = float(jax_row["first_loss"])
    assert abs(first - float(torch_row["first_loss"])) <= 1e-4 * abs(first)
    assert float(jax_row["gflop"]) > 0 and float(torch_row["ratio"]) > 0
    assert jax_row["vs_torchdyn"] == ""  # no torchdyn row asked for


def test_kernel_profile_accounts_for_the_step(tmp_path: Path) -> None:
    """The profile's rows, the ``(rest)`` row of the kinds below the threshold included,
    share out all kernel time, and a step of the peer problem runs matmuls (XLA's ``dot``
    or YNNPACK's ``ynn_fusion``) among its kernels."""
    pytest.importorskip("jax")
    run_module(
        "benchmarks.kernel_profile",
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
    run_module("benchmarks.kernel_profile", "--problem", "run", "--config", str(config),
               "--where", "controller=oes", "seed=0", "--horizon", "0.1", "--steps", "1",
               "--gradient", "backprop", "--out", str(tmp_path))  # fmt: skip
    [table] = tmp_path.glob("kernel-profile-run-*.csv")
    with table.open() as handle:
        rows = list(csv.DictReader(handle))
    assert abs(sum(float(row["share"]) for row in rows) - 1.0) < 1e-9
    assert {row["problem"] for row in rows} == {"run"}
    notes = table.with_suffix(".md").read_text()
    assert f"of `{config}`" in notes and "horizon 0.1 s" in notes


def test_suite_runs_every_benchmark_into_one_table(tmp_path: Path) -> None:
    run_module("benchmarks.suite", "--quick", "--out", str(tmp_path))
    [table] = [path for path in tmp_path.glob("*.csv") if path.name[:4].isdigit()]
    with table.open() as handle:
        rows = list(csv.DictReader(handle))
    benchmarks = {row["benchmark"] for row in rows}
    assert benchmarks == {
        "roofline",
        "model-epoch",
        "policy-step",
        "peer-problem",
        "end-to-end",
        "sweep-throughput",
        "parameter-sweep",
    }
    assert all(float(row["median_s"]) > 0 and row["host"] and row["torch"] for row in rows)
    bounded = [row for row in rows if row["benchmark"] in ("model-epoch", "policy-step")]
    assert bounded and all(float(row["ratio"]) > 0 for row in bounded)
    [epoch] = [row for row in rows if row["benchmark"] == "model-epoch"]
    assert epoch["case"] == "derivative loss, 1 steps, shards 1, 1 thread(s)"  # 320 / 256
    steps = [row for row in rows if row["benchmark"] == "policy-step"]
    cases = sorted(row["case"] for row in steps)
    assert cases == ["oes, adjoint, shards 1", "oes, backprop, shards 1"]
    [end_to_end] = [row for row in rows if row["benchmark"] == "end-to-end"]
    assert "peak RSS" in end_to_end["note"]
    assert (tmp_path / table.name.replace(".csv", ".md")).is_file()
    # each benchmark's own file is kept beside the combined one
    [sweep] = tmp_path.glob("sweep-throughput-*.csv")
    with sweep.open() as handle:
        one, two = list(csv.DictReader(handle))
    assert (one["workers"], two["workers"], one["runs"]) == ("1", "2", "3")
    for row in (one, two):
        assert 0 < float(row["startup_s"]) < float(row["total_s"])
        assert float(row["steady_runs_per_min"]) > 0
    assert float(one["steady_speedup"]) == 1.0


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


def test_parameter_sweep_compiles_once_for_every_plant(tmp_path: Path) -> None:
    """Shared programs compile a run's three plant programs (initial states, rollout,
    energies) once for the whole sweep; per-run programs compile them again for every run."""
    run_module("benchmarks.parameter_sweep", "--runs", "4", "--before-runs", "3",
               "--plants", "6", "--alone", "2", "--out", str(tmp_path))  # fmt: skip
    [path] = tmp_path.glob("parameter-sweep-*.csv")
    with path.open() as handle:
        per_run, shared, batch, alone = list(csv.DictReader(handle))
    assert (per_run["runs"], shared["runs"], batch["runs"], alone["runs"]) == ("3", "4", "6", "2")
    assert int(per_run["compiles"]) >= 3 * 3 and int(shared["compiles"]) <= 3
    assert float(shared["rss_growth"]) > 0 and float(shared["steady_runs_per_min"]) > 0
    assert float(batch["plant_episodes_per_s"]) > 0 and float(alone["speedup"]) == 1.0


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
    run_module("benchmarks.run_profile", "configs/quick-simulate.yaml", "--where", "mass=0.5",
               "task=swingup", "seed=0", "--out", str(tmp_path))  # fmt: skip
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
    run_module("benchmarks.run_phases", str(config), "--where", "controller=pd_plus", "seed=0",
               "--out", str(tmp_path))  # fmt: skip
    [path] = tmp_path.glob("run-phases-*.csv")
    with path.open() as handle:
        rows = {row["loop"]: row for row in csv.DictReader(handle)}
    loops = [row for name, row in rows.items() if name.isdigit()]
    assert [int(row["steps"]) for row in loops] == [10, 5, 10]  # warm-up fit, theta, phi
    assert all(float(row["per_step_s"]) > 0 for row in loops)
    assert int(rows["compile"]["steps"]) > 0 and float(rows["compile"]["full_s"]) > 0
    assert float(rows["estimate"]["full_s"]) >= float(rows["calibration"]["full_s"])


def test_policy_floor_counts_the_run_s_policy_steps_at_the_machine_rate(tmp_path: Path) -> None:
    config = jax_colearn_config(tmp_path)
    run_module("benchmarks.policy_floor", str(config), "--where", "controller=oes", "seed=0",
               "--steps", "1", "--batches", "4", "8", "--out", str(tmp_path))  # fmt: skip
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


def test_sweep_estimate_records_a_killed_shape_and_counts_it_in_no_total(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import benchmarks.sweep_estimate as sweep_estimate
    from phbench.sweep.estimate import Apart

    config = eta_sweep(tmp_path, {"controller": "pd_plus"}, seeds=2)
    killed = Apart(None, -9, 2048.4, 12.3)
    monkeypatch.setattr(sweep_estimate, "calibrate_apart", lambda *args: (None, killed))
    sweep_estimate.main([str(config), "--where", "eta=0.01", "--out", str(tmp_path)])
    [path] = tmp_path.glob("sweep-estimate-*.csv")
    with path.open() as handle:
        [row, total, _wall] = list(csv.DictReader(handle))
    assert (row["shape"], row["status"], row["peak_rss_mb"]) == (
        "eta=0.01", "killed (signal 9)", "2048"
    )  # fmt: skip
    assert (row["loops"], row["per_run_s"]) == ("died after 12 s", "")
    assert (int(total["runs"]), float(total["per_run_s"])) == (0, 0.0)
    with pytest.raises(SystemExit, match="selects no shape"):
        sweep_estimate.main([str(config), "--where", "eta=5", "--out", str(tmp_path)])


def test_sweep_estimate_records_every_shape_and_the_sweep_s_totals(tmp_path: Path) -> None:
    options = {"controller": "pd_plus", "iters": 9, "batch": 4, "horizon": 0.2, "test": 4,
               "eval_horizon": 0.4, "certificate": False}  # fmt: skip
    config = eta_sweep(tmp_path, options, seeds=3)
    run_module("benchmarks.sweep_estimate", str(config), "--workers", "2", "--out", str(tmp_path))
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
