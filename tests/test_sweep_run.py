"""Running sweeps: tables, failure isolation, resume, interruption, executors, summary."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import yaml
from cli_runner import run_cli

import phbench.results as results
from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.runner import run_sweep
from phbench.sweep.store import MARKER

TESTS = Path(__file__).parent
#: Columns that differ between two executions of the same run (timing and provenance).
VOLATILE = ("wall_time_s", "started_at", "seconds", "provenance.")


def probe_config(name: str, sweep: dict, **options: object) -> dict:
    return {
        "name": name,
        "experiment": {"kind": "probe", "module": "sweep_kinds"},
        "base": {"system": {"name": "planar"}, "options": options},
        "sweep": sweep,
    }


def sweep(data: dict, root: Path, executor: object = None, **kwargs: object):  # type: ignore[no-untyped-def]
    config = parse_config(data, "t.yaml")
    return run_sweep(
        config, "t.yaml", executor or InProcess(), root, stream=io.StringIO(), **kwargs
    )


def stable(table: pd.DataFrame) -> pd.DataFrame:
    """A table without timing and provenance columns, in a fixed row order."""
    keep = [column for column in table.columns if not column.startswith(VOLATILE)]
    order = [column for column in ("run_id", "trajectory", "i") if column in keep]
    return table[keep].sort_values(order).reset_index(drop=True)


def assert_same_tables(left: dict[str, pd.DataFrame], right: dict[str, pd.DataFrame]) -> None:
    """The same tables, bit for bit, but for the volatile columns."""
    assert sorted(left) == sorted(right)
    for name in left:
        pd.testing.assert_frame_equal(stable(left[name]), stable(right[name]), check_exact=True)


def test_failure_and_divergence_are_isolated(tmp_path: Path) -> None:
    outcomes = ["ok", "fail", "diverge", "ok"]
    scales = [1.0, 1.0, 1.0, 2.0]
    data = probe_config(
        "iso", {"zip": [{"base.options.outcome": outcomes, "base.options.scale": scales}]}
    )
    report = sweep(data, tmp_path)
    assert report.counts == {"ok": 2, "failed": 1, "diverged": 1, "lost": 0, "elsewhere": 0}
    tables = results.load(report.folder)
    runs = tables["runs"].set_index("experiment.options.outcome")
    assert runs.loc["ok", "status"].tolist() == ["ok", "ok"]
    assert runs.loc["fail", "status"] == "failed"
    assert runs.loc["fail", "error"] == "RuntimeError: probe asked to fail"
    assert runs.loc["diverge", "status"] == "diverged"
    assert runs.loc["diverge", "error"] == "probe diverged"
    assert "probe asked to fail" in tables["errors"]["traceback"].iloc[0]
    assert tables["values"]["run_id"].nunique() == 3  # ok and diverged runs keep tables
    for column in ("provenance.phbench", "provenance.git_commit", "provenance.host", "seed"):
        assert column in tables["runs"]


def test_rerun_skips_finished_runs_and_never_duplicates(tmp_path: Path) -> None:
    data = probe_config("resume", {"zip": [{"base.options.outcome": ["ok", "fail"]}]})
    first = sweep(data, tmp_path)
    again = sweep(data, tmp_path)
    assert again.cached == 2 and sum(again.counts.values()) == 0
    retried = sweep(data, tmp_path, rerun="failed")
    assert retried.cached == 1 and retried.counts["failed"] == 1
    forced = sweep(data, tmp_path, rerun="all")
    assert forced.cached == 0 and forced.counts["ok"] == 1 and forced.counts["failed"] == 1
    tables = results.load(first.folder)
    assert len(tables["runs"]) == 2 and tables["runs"]["run_id"].is_unique
    assert len(tables["values"]) == 3


def test_seeds_reproduce_simulations(tmp_path: Path) -> None:
    data = {
        "name": "sim",
        "base": {
            "system": {"name": "two_link", "parameters": "sample"},
            "options": {"horizon": 0.2, "dt": 0.05, "batch": 2, "u": 0.3, "trajectories": True},
        },
        "sweep": {"seeds": [0, 1]},
    }
    first = results.load(sweep(data, tmp_path / "a").folder)
    second = results.load(sweep(data, tmp_path / "b").folder)
    assert sorted(first) == ["episodes", "runs", "trajectories"]
    assert (first["runs"]["status"] == "ok").all()
    assert len(first["episodes"]) == 4 and len(first["trajectories"]) == 2 * 2 * 5
    assert_same_tables(first, second)


def test_killed_sweep_resumes_to_the_same_tables(tmp_path: Path) -> None:
    data = probe_config("kill", {"seeds": list(range(10))}, sleep=0.3)
    path = tmp_path / "kill.yaml"
    path.write_text(yaml.safe_dump(data))
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
    }
    args = ["sweep", str(path), "--workers", "1"]
    command = [sys.executable, "-m", "phbench.cli.main", *args]
    runs = tmp_path / "results" / "kill" / "runs"
    process = subprocess.Popen(
        command,
        cwd=tmp_path,
        env=env,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    while len(list(runs.glob(f"*/{MARKER}"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    finished_before = len(list(runs.glob(f"*/{MARKER}")))
    assert 3 <= finished_before < 10

    resumed = run_cli(*args, cwd=tmp_path)  # in this process, where tests/ is on sys.path
    assert resumed.returncode == 0, resumed.stderr
    assert f"{finished_before} already finished" in resumed.stderr
    reference = sweep(data, tmp_path / "reference")
    assert_same_tables(results.load(runs.parent), results.load(reference.folder))
    assert results.load(runs.parent)["runs"]["run_id"].is_unique
    assert not [path for path in runs.rglob("*") if path.name.endswith(".tmp")]


def test_summary_and_csv_export(tmp_path: Path) -> None:
    data = probe_config("summary", {"zip": [{"base.options.outcome": ["ok", "diverge"]}]})
    folder = sweep(data, tmp_path).folder
    summary = run_cli("summary", str(folder), "--csv", str(tmp_path / "csv"))
    assert summary.returncode == 0, summary.stderr
    out = summary.stdout
    assert "experiment.options.outcome" in out and "mean_x" in out
    assert "2 runs in" in out and "ok 1, failed 0, diverged 1" in out
    assert sorted(path.name for path in (tmp_path / "csv").iterdir()) == ["runs.csv", "values.csv"]
    assert len(pd.read_csv(tmp_path / "csv" / "values.csv")) == 6
