"""Progress, on stderr: the one meter of the training loops, the runs of every experiment kind,
the sweeps and their calibrations.

Four levels, each reporting to the one above it:

- **steps.** The training loops (``phbench.policy.training.train_policy``: one report per
  optimizer step; ``phbench.models.training.fit``: one per epoch) call
  ``report_step(done, total, loss)``. It goes to every sink installed for the time of the
  run (``reporting``; the innermost first), and to nowhere when none is, so the loops know
  nothing about terminals, logs or workers. A sink that returns True asks the loop to end,
  which it does at once (``phbench.sweep.estimate`` times a few steps of each loop so).
- **phases.** A run's loop calls its ``Reporter`` after each phase; ``PhaseProgress`` prints
  ``[k/K] phase   loss L   elapsed E s   left ~R s``, the time left extrapolated from the
  mean time per finished phase. A run without outer iterations (a ``policy`` run or a
  fixed-paradigm ``colearn`` run: one phase) has no ``[k/K]``, a last phase no ``left``,
  and a phase that trained nothing (a controller whose every parameter is a constant; loss
  None) says ``nothing to train`` in place of its loss.
- **a run.** The worker that executes a run names it for the time of the run (``running``).
  A kind whose runs take long (``fit``, ``policy``, ``colearn``) wraps its work in
  ``run_progress(phases, iterations)``: the reporter it yields goes to the loop, and it
  receives the steps of every training loop in between. It writes to the worker's stderr:
  the terminal for this process and the process pool, the worker's log on Dask.

  - after each phase:
    ``run 3f2a9c01 seed=0 [1/3] theta    loss 0.0012   elapsed 61.2 s   left ~98.0 s``;
  - during a phase, at most every ``TERMINAL_INTERVAL_S`` seconds on a terminal and every
    ``LOG_INTERVAL_S`` elsewhere (``PHBENCH_PROGRESS_S`` overrides both):
    ``run 3f2a9c01 seed=0 phase 2/7 step 120/300 loss 0.0051   elapsed 75.0 s   phase left
    ~30.1 s`` (from the mean time per step of the loop so far; ``?`` at its first step).
- **a sweep.** ``SweepProgress`` logs a line per finished run and keeps a live counter with
  an ETA, ``[7/12] ok 5 failed 1 diverged 0 cached 1 | ETA 0:00:14``: on a terminal one
  line rewritten in place, elsewhere (logs, CI) appended to each run's log line.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any, Protocol, TextIO

# -- steps of the training loops ----------------------------------------------------------


class StepSink(Protocol):
    """Receives the steps of the loop that runs now: ``done`` of ``total`` steps, the
    loop's latest loss. Returns True to ask the loop to stop after this step."""

    def __call__(self, done: int, total: int, loss: float) -> bool | None: ...


_SINKS: ContextVar[tuple[StepSink, ...]] = ContextVar("phbench_step_sinks", default=())


@contextmanager
def reporting(sink: StepSink) -> Iterator[None]:
    """Send the steps of every loop run inside the ``with`` block to ``sink`` too."""
    token = _SINKS.set((sink, *_SINKS.get()))
    try:
        yield
    finally:
        _SINKS.reset(token)


def report_step(done: int, total: int, loss: float) -> bool:
    """A loop finished step ``done`` of ``total`` with ``loss``; to the installed sinks.
    True: a sink asks the loop to stop now."""
    stops = [bool(sink(done, total, loss)) for sink in _SINKS.get()]
    return any(stops)


# -- phases of a run ----------------------------------------------------------------------


class Reporter(Protocol):
    """Called after each phase with its name, the outer iteration and its final loss (None
    when the phase had nothing to train)."""

    def __call__(self, phase: str, iteration: int, loss: float | None) -> None: ...


class PhaseProgress:
    """Prints a line per finished phase to ``stream`` (stderr by default).

    Arguments:
        phases: how many phases the run has in all (for the time-left estimate).
        iterations: K, the number of outer iterations (for display).
        prefix: text in front of every line (which run it is).
    """

    def __init__(
        self, phases: int, iterations: int, stream: TextIO | None = None, prefix: str = ""
    ) -> None:
        self.phases = phases
        self.iterations = iterations
        self.prefix = prefix
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self.start = time.perf_counter()

    def __call__(self, phase: str, iteration: int, loss: float | None) -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.start
        phases_left = max(self.phases - self.done, 0)
        counter = f"[{iteration}/{self.iterations}] " if self.iterations else ""
        result = "nothing to train" if loss is None else f"loss {loss:11.5g}"
        left = f"   left ~{elapsed / self.done * phases_left:6.1f} s" if phases_left else ""
        print(
            f"{self.prefix}{counter}{phase:8s} {result}   elapsed {elapsed:7.1f} s{left}",
            file=self.stream,
            flush=True,
        )


# -- a run, from any worker ---------------------------------------------------------------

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


# -- the runs of a sweep ------------------------------------------------------------------


class SweptRun(Protocol):
    """What the sweep's lines name of a run (``phbench.sweep.spec.RunSpec``): its id and
    its swept values by their ``runs`` column."""

    @property
    def run_id(self) -> str: ...

    @property
    def swept(self) -> dict[str, Any]: ...


def _duration(seconds: float) -> str:
    seconds = round(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def swept_text(run: SweptRun) -> str:
    """``mass=0.5 seed=0``: the swept values of a run, by the last part of the key."""
    return " ".join(f"{key.rsplit('.', 1)[-1]}={value}" for key, value in run.swept.items())


class SweepProgress:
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

    def finished(self, run: SweptRun, status: str, wall: float, message: str = "") -> None:
        """Log one run and update the counter."""
        self.counts[status] += 1
        note = f": {message}" if message and status != "ok" else ""
        self._write(f"run {run.run_id} {status:<8} {wall:6.2f} s  {swept_text(run)}{note}")

    def close(self) -> None:
        if self.live:
            self.stream.write("\n")
            self.stream.flush()
