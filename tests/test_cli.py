"""The command line: help, list, simulate, and one-line errors for user mistakes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest


def phbench(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "phbench.cli.main", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_help_names_every_command() -> None:
    result = phbench("--help")
    assert result.returncode == 0
    for command in ("list", "simulate"):
        assert command in result.stdout


def test_list_shows_three_systems_and_two_backends() -> None:
    """The built-ins (an installed third-party plugin, e.g. examples/duffing, may join)."""
    rows = [line.split() for line in phbench("list").stdout.splitlines()[1:]]
    rows = [row for row in rows if row[2] == "phbench"]
    assert sorted(row[1] for row in rows if row[0] == "system") == [
        "planar",
        "torsional",
        "two_link",
    ]
    assert sorted(row[1] for row in rows if row[0] == "backend") == ["jax", "torch"]
    kinds = ["colearn", "fit", "policy", "simulate"]
    assert sorted(row[1] for row in rows if row[0] == "experiment") == kinds


@pytest.mark.parametrize("backend", ["torch", "jax"])
def test_simulate_stores_one_run_with_its_trajectories(tmp_path: Path, backend: str) -> None:
    result = phbench(
        *("simulate", "two_link", "--backend", backend, "--u", "0.5", "--horizon", "0.5"),
        *("--dt", "0.01", "--batch", "3", "--trajectories", "--results", str(tmp_path)),
    )
    assert result.returncode == 0, result.stderr
    assert "1 runs in" in result.stdout and "ok 1" in result.stdout
    [folder] = (tmp_path / "simulate" / "runs").iterdir()
    table = pd.read_parquet(folder / "trajectories.parquet")
    assert len(table) == 3 * 51
    assert {"trajectory", "t", "q1", "q2", "p1", "p2", "u1", "u2", "H"} <= set(table.columns)
    assert np.allclose(table["u1"], 0.5)
    first = table[table.trajectory == 0]
    assert first["t"].is_monotonic_increasing and first["t"].iloc[-1] == pytest.approx(0.5)
    assert len(pd.read_parquet(folder / "episodes.parquet")) == 3


def test_simulate_default_output_stays_in_results(tmp_path: Path) -> None:
    result = phbench("simulate", "planar", "--horizon", "0.1", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert len(list((tmp_path / "results" / "simulate" / "runs").glob("*/complete.json"))) == 1


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["simulate", "pendulum9"], "pendulum9"),
        (["simulate", "planar", "--backend", "numpyish"], "numpyish"),
        (["simulate", "planar", "--task", "hop"], "hop"),
        (["simulate", "planar", "--param", "mass=heavy"], "mass"),
        (["simulate", "planar", "--param", "colour=1"], "colour"),
        (["simulate", "planar", "--horizon", "-1"], "horizon"),
        (["simulate", "planar", "--horizon", "1", "--dt", "0.3"], "whole number"),
        (["simulate", "planar", "--batch", "0"], "batch"),
        (["simulate", "planar", "--name", "../outside"], "name"),
    ],
)
def test_user_errors_are_one_line_with_exit_code_2(args: list[str], names: str) -> None:
    result = phbench(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and names in lines[0]
    assert "Traceback" not in result.stderr
