"""``phbench sweep --dry-run --estimate``: a few timed steps per shape of run.

The timing sink cuts every training loop to its first step plus ``TIMED_STEPS``; the
estimate adds the steps it cut at the mean time of those it timed; the runs of a sweep
are spread over the workers longest first.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml
from cli_runner import run_cli

import phbench.sweep.estimate as estimate_module
from phbench.progress import report_step, reporting
from phbench.sweep.config import load_config
from phbench.sweep.estimate import (
    TIMED_STEPS,
    Apart,
    Loop,
    LoopTimer,
    calibrate,
    run_apart,
    schedule,
    shapes,
)
from phbench.sweep.expand import expand

POLICY_SWEEP = {
    "name": "tiny-policy",
    "experiment": {"kind": "policy"},
    "base": {
        "system": {"name": "torsional"},
        "task": "swingup",
        "backend": {"name": "torch", "dtype": "float64"},
        "options": {
            "controller": "pd_plus",
            "iters": 9,
            "batch": 4,
            "horizon": 0.2,
            "test": 4,
            "eval_horizon": 0.4,
            "certificate": False,
            "gain_grid": False,  # not 120 gain points on 256 states in every calibration
        },
    },
    "sweep": {"grid": {"base.options.eta": [1e-3, 1e-2]}, "seeds": [0, 1, 2]},
}


def test_the_timer_stops_each_loop_after_its_timed_steps() -> None:
    timer = LoopTimer()
    ran = []
    with reporting(timer):
        for total in (10, 2):
            for done in range(1, total + 1):
                ran.append(done)
                if report_step(done, total, 0.0):
                    break
    assert ran == [1, 2, 3, 4, 1, 2]
    assert [(loop.total, loop.done) for loop in timer.loops] == [(10, 1 + TIMED_STEPS), (2, 2)]
    assert timer.loops[1].skipped_s == 0.0


def test_the_cut_steps_are_added_at_the_timed_rate() -> None:
    loop = Loop(total=100, done=4, after_first_s=0.6)
    assert loop.per_step_s == pytest.approx(0.2)
    assert loop.skipped_s == pytest.approx(96 * 0.2)


def test_runs_are_spread_longest_first() -> None:
    assert schedule([2.0, 4.0, 3.0, 3.0], 2) == 6.0  # 4 + 2 | 3 + 3
    assert schedule([5.0, 1.0], 4) == 5.0
    assert schedule([1.0, 2.0, 3.0], 1) == 6.0


def test_runs_that_differ_only_in_their_seed_are_one_shape(tmp_path: Path) -> None:
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(POLICY_SWEEP))
    runs = expand(load_config(path), str(path))
    grouped = shapes(runs)
    assert len(runs) == 6 and [len(members) for members in grouped.values()] == [3, 3]
    estimate = calibrate(runs[0], 3)
    assert estimate.status == "ok" and estimate.runs == 3
    policy_loops = [loop for loop in estimate.loops if loop.total == 9]
    assert [loop.done for loop in policy_loops] == [1 + TIMED_STEPS]
    assert estimate.per_run_s > estimate.calibration_s > 0


def test_the_cli_prints_the_estimate_and_refuses_it_without_dry_run(tmp_path: Path) -> None:
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump({**POLICY_SWEEP, "sweep": {"seeds": [0, 1]}}))
    results = ["--results", str(tmp_path / "results")]
    estimated = run_cli("sweep", str(path), "--dry-run", "--estimate", "--workers", "1", *results)
    assert estimated.returncode == 0, estimated.stderr
    assert estimated.stdout.count("2 runs x") == 1
    assert "2 runs:" in estimated.stdout and "at 1 workers" in estimated.stdout
    assert not (tmp_path / "results").exists()  # nothing stored
    refused = run_cli("sweep", str(path), "--estimate", *results)
    assert refused.returncode == 2
    assert "--estimate goes with --dry-run" in refused.stderr


#: A call that holds ``HELD_MB`` MiB past the parent's first reading of its peak memory
#: (after 1 s) and then dies of SIGABRT, as a run the out-of-memory killer ends (SIGKILL).
HELD_MB = 256
HOLD_AND_ABORT = f"""
import os, time
held = b"x" * ({HELD_MB} << 20)
time.sleep(1.5)
os.abort()
"""


def test_a_call_apart_returns_its_result_or_how_its_process_died() -> None:
    process = run_apart(os.getpid)
    assert process.result > 0 and process.result != os.getpid() and process.exitcode == 0
    process = run_apart(exec, HOLD_AND_ABORT, {})
    assert process.result is None and process.exitcode == -6
    assert process.death() == "killed by signal 6" and process.seconds > 1.5
    assert process.peak_mb is not None and process.peak_mb >= HELD_MB  # read before it died


def test_the_cli_reports_a_calibration_killed_for_memory_and_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump({**POLICY_SWEEP, "sweep": {"seeds": [0, 1]}}))
    killed = Apart(None, -9, 2048.4, 12.3)
    monkeypatch.setattr(estimate_module, "calibrate_apart", lambda *args, **kw: (None, killed))
    results = ["--results", str(tmp_path / "results")]
    result = run_cli("sweep", str(path), "--dry-run", "--estimate", *results)
    assert result.returncode == 1, result.stderr
    out = result.stdout
    assert "calibration process killed by signal 9 (SIGKILL" in out
    assert "after 12 s, peak 2048 MiB" in out and "runs:" not in out  # no total without runs
