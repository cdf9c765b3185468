"""Progress inside a run: its phases and the steps of its training loops, from any worker.

The worker that executes a run names it for the time of the run (``running``). A kind
whose runs take long wraps its work in ``run_progress(phases, iterations)``: the reporter
it yields goes to the loop (``phbench.colearn``'s ``report``, called after each phase), and
it receives the steps of every training loop in between (``phbench.progress``). It writes
to the worker's stderr: the terminal for this process and the process pool, the worker's
log on Dask.

- after each phase:
  ``run 3f2a9c01 seed=0 [1/3] theta    loss 0.0012   elapsed 61.2 s   left ~98.0 s``
  (the time left is the mean time per finished phase times the phases left);
- during a phase, at most every ``TERMINAL_INTERVAL_S`` seconds on a terminal and every
  ``LOG_INTERVAL_S`` elsewhere (``PHBENCH_PROGRESS_S`` overrides both):
  ``run 3f2a9c01 seed=0 phase 2/7 step 120/300 loss 0.0051   elapsed 75.0 s   phase left
  ~30.1 s`` (from the mean time per step of the loop so far; ``?`` at its first step).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import TextIO

from phbench.policy.progress import PhaseProgress
from phbench.progress import reporting

TERMINAL_INTERVAL_S = 5.0
LOG_INTERVAL_S = 30.0
INTERVAL_ENV = "PHBENCH_PROGRESS_S"

_CURRENT_RUN: ContextVar[str] = ContextVar("phbench_current_run", default="")


@contextmanager
def running(label: str) -> Iterator[None]:
    """Name the run this worker executes (``run <id> <swept values>``) until it ends."""
    token = _CURRENT_RUN.set(label)
    try:
        yield
    finally:
        _CURRENT_RUN.reset(token)


def step_interval(stream: TextIO) -> float:
    """Seconds between two step lines on ``stream``."""
    configured = os.environ.get(INTERVAL_ENV, "").strip()
    if configured:
        return float(configured)
    return TERMINAL_INTERVAL_S if stream.isatty() else LOG_INTERVAL_S


class RunProgress(PhaseProgress):
    """The phase lines of ``PhaseProgress`` and, as ``step``, the sink of the loops' steps."""

    def __init__(
        self, phases: int, iterations: int, stream: TextIO | None = None, prefix: str = ""
    ) -> None:
        super().__init__(phases, iterations, stream, prefix)
        self.interval = step_interval(self.stream)
        self.last_line = time.perf_counter()
        self.loop_start = self.last_line

    def step(self, done: int, total: int, loss: float) -> None:
        """One finished step of the loop that runs now; a line when the interval is up."""
        now = time.perf_counter()
        if done == 1:
            self.loop_start = now
        if now - self.last_line < self.interval:
            return
        self.last_line = now
        per_step = (now - self.loop_start) / (done - 1) if done > 1 else None
        left = "?" if per_step is None else f"~{per_step * (total - done):6.1f} s"
        print(
            f"{self.prefix}phase {self.done + 1}/{self.phases} step {done}/{total} "
            f"loss {loss:11.5g}   elapsed {now - self.start:7.1f} s   phase left {left}",
            file=self.stream,
            flush=True,
        )


@contextmanager
def run_progress(phases: int, iterations: int) -> Iterator[RunProgress]:
    """The progress of the current run (``phases`` phases over ``iterations`` outer
    iterations), receiving the steps of every loop inside the ``with`` block."""
    label = _CURRENT_RUN.get()
    progress = RunProgress(phases, iterations, prefix=f"{label} " if label else "")
    with reporting(progress.step):
        yield progress
