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
from benchmark_runs import REPO, run_module

from benchmarks.roofline import PRODUCTS

pytestmark = pytest.mark.long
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
        assert row["torch_threads"] == ("1" if row["backend"] == "torch" else "")
        assert float(row["min_s"]) <= float(row["median_s"]) <= float(row["max_s"])
        assert float(row["state_steps_per_s"]) > 0
        assert (row["compile_s"] != "") == (row["backend"] == "jax")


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

        from benchmarks.roofline import xla_costs

        a, b = np.ones((8, 300), np.float32), np.ones((300, 50), np.float32)
        assert xla_costs(lambda x, y: x @ y, a, b)["flops"] == 2 * 8 * 300 * 50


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
        *("--threads", "1", "--batch", "4", "--steps", "1", "--shards", "1"),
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
