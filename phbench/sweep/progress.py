"""Progress of a sweep on stderr: a log line per run and a live counter with an ETA.

On a terminal the counter is one line rewritten in place; elsewhere (logs, CI) it is
appended to each run's log line instead.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from phbench.sweep.spec import RunSpec


def _duration(seconds: float) -> str:
    seconds = round(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def swept_text(run: RunSpec) -> str:
    """``mass=0.5 seed=0``: the swept values of a run, by the last part of the key."""
    return " ".join(f"{key.rsplit('.', 1)[-1]}={value}" for key, value in run.swept.items())


class Progress:
    """Counts of a sweep's runs: ``cached`` were finished before it started."""

    def __init__(self, total: int, cached: int, stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self.live = self.stream.isatty()
        self.total, self.cached = total, cached
        self.counts = {"ok": 0, "failed": 0, "diverged": 0, "lost": 0, "elsewhere": 0}
        self.started = time.monotonic()

    @property
    def done(self) -> int:
        return sum(self.counts.values())

    def line(self) -> str:
        """``[7/12] ok 5 failed 1 diverged 0 cached 1 | ETA 0:00:14``."""
        finished = self.cached + self.done
        remaining = self.total - finished
        eta = "-"
        if self.done:
            eta = _duration((time.monotonic() - self.started) / self.done * remaining)
        counts = " ".join(
            f"{status} {n}"
            for status, n in self.counts.items()
            if n or status not in ("lost", "elsewhere")
        )
        return f"[{finished}/{self.total}] {counts} cached {self.cached} | ETA {eta}"

    def _write(self, text: str) -> None:
        if self.live:
            self.stream.write(f"\r\033[K{text}\n{self.line()}")
        else:
            self.stream.write(f"{text}  {self.line()}\n")
        self.stream.flush()

    def start(self, description: str) -> None:
        todo = self.total - self.cached
        self._write(
            f"{self.total} runs, {self.cached} already finished, {todo} to run ({description})"
        )

    def finished(self, run: RunSpec, status: str, wall: float, message: str = "") -> None:
        """Log one run and update the counter."""
        self.counts[status] += 1
        note = f": {message}" if message and status != "ok" else ""
        self._write(f"run {run.run_id} {status:<8} {wall:6.2f} s  {swept_text(run)}{note}")

    def close(self) -> None:
        if self.live:
            self.stream.write("\n")
            self.stream.flush()
