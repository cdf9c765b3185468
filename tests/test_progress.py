"""The one progress meter (``phbench.progress``): the lines of a run's steps and phases and of
a sweep's runs, in the formats docs/sweep.md shows."""

from __future__ import annotations

import io
import re
from dataclasses import dataclass, field
from typing import Any

import pytest

from phbench.progress import (
    INTERVAL_ENV,
    SweepProgress,
    report_step,
    run_progress,
    running,
    swept_text,
)

SECONDS = r" +\d+\.\d s"


@dataclass(frozen=True)
class Run:
    run_id: str
    swept: dict[str, Any] = field(default_factory=dict)


def test_a_run_prints_its_steps_and_phases_under_its_name(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(INTERVAL_ENV, "0")  # a line for every step
    with running("run 3f2a9c01 seed=0"), run_progress(phases=2, iterations=1) as report:
        report_step(1, 3, 0.5)
        report_step(2, 3, 0.25)
        report("theta", 1, 0.125)
        report("phi", 1, None)
    lines = capsys.readouterr().err.splitlines()
    name = r"run 3f2a9c01 seed=0 "
    assert re.fullmatch(
        name + r"phase 1/2 step 1/3 loss +0\.5   elapsed" + SECONDS + r"   phase left \?", lines[0]
    )
    assert re.fullmatch(
        name + r"phase 1/2 step 2/3 loss +0\.25   elapsed" + SECONDS + r"   phase left ~" + SECONDS,
        lines[1],
    )
    assert re.fullmatch(
        name + r"\[1/1\] theta    loss +0\.125   elapsed" + SECONDS + r"   left ~" + SECONDS,
        lines[2],
    )
    assert re.fullmatch(name + r"\[1/1\] phi      nothing to train   elapsed" + SECONDS, lines[3])
    assert len(lines) == 4


def test_steps_outside_a_run_go_nowhere(capsys: pytest.CaptureFixture[str]) -> None:
    assert report_step(1, 3, 0.5) is False
    assert capsys.readouterr().err == ""


def test_a_sweep_logs_each_run_with_its_counter() -> None:
    stream = io.StringIO()  # not a terminal: the counter ends every line
    progress = SweepProgress(total=3, cached=1, stream=stream)
    progress.start("in this process")
    run = Run("abc", {"experiment.options.u": 0.5, "seed": 0})
    progress.finished(run, "failed", 1.234, "ValueError: boom")
    progress.close()
    start, finished = stream.getvalue().splitlines()
    assert start == (
        "3 runs, 1 already finished, 2 to run (in this process)  "
        "[1/3] ok 0 failed 0 diverged 0 cached 1 | ETA -"
    )
    assert re.fullmatch(
        r"run abc failed     1\.23 s  u=0\.5 seed=0: ValueError: boom  "
        r"\[2/3\] ok 0 failed 1 diverged 0 cached 1 \| ETA 0:00:0\d",
        finished,
    )
    assert swept_text(run) == "u=0.5 seed=0"
