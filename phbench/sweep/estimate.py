"""A calibrated estimate of a sweep's time: a few timed steps of every shape of run.

Runs that differ only in their seed do the same computation at the same cost, so the runs
of a sweep fall into *shapes*: the spec without its seed. ``calibrate`` runs the first run
of a shape once with a progress sink (``phbench.progress``) that times
the steps of every training loop (policy optimizer steps, model-fit epochs) and asks each
loop to stop after ``TIMED_STEPS`` steps beyond its first, whose time holds the
compilation. The run goes on after each cut-short loop, so what is not a loop step (data
collection, the records and evaluations on the true plant, compilations) is measured
whole. With W the wall time of the calibration run and, for each loop l, N_l its full step
count, n_l the steps it ran and s_l its mean seconds per step after the first,

    estimate (s) = W + sum_l (N_l - n_l) s_l.

What it does not see: a model fit that would stop early by its patience (the estimate is
then high), the policy checkpoints' evaluations between the steps it skipped
(``checkpoints``), and a step time that changes during training (dopri5's adaptive steps).
``schedule`` spreads the runs over the workers longest first; workers are assumed not to
slow each other, so it holds for at most one worker per core. With more than one worker,
the calibration runs under the pool workers' one-thread limits (``limit_threads``).

``calibrate_apart`` runs ``calibrate`` in a fresh (spawned) process of its own, as a pool
worker runs a run: the shape's peak memory is then its own (what one worker of that shape
needs), and a shape whose process dies (the kernel's out-of-memory killer) is reported,
not the end of the estimate. ``calibrate_shapes`` does so for each shape of a sweep, for
``phbench sweep --dry-run --estimate`` and ``benchmarks.diagnostics.sweep_estimate``.
"""

from __future__ import annotations

import contextlib
import heapq
import multiprocessing
import resource
import signal
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from phbench.progress import reporting, swept_text
from phbench.sweep.spec import RunSpec, canonical_json
from phbench.sweep.worker import compute

#: steps of each loop timed after its first one
TIMED_STEPS = 3


@dataclass
class Loop:
    """One training loop seen by the sink: its full step count, the steps it ran, and the
    time from the end of its first step to the end of its last one (s)."""

    total: int
    done: int = 1
    after_first_s: float = 0.0

    @property
    def per_step_s(self) -> float:
        """Mean seconds per step after the first (0 when only the first ran)."""
        return self.after_first_s / (self.done - 1) if self.done > 1 else 0.0

    @property
    def skipped_s(self) -> float:
        """Seconds the steps that did not run would have taken."""
        return (self.total - self.done) * self.per_step_s


@dataclass
class LoopTimer:
    """The calibration's step sink: one ``Loop`` per loop, each stopped after
    ``timed_steps`` steps beyond its first."""

    timed_steps: int = TIMED_STEPS
    loops: list[Loop] = field(default_factory=list)
    _first_end: float = 0.0

    def __call__(self, done: int, total: int, loss: float) -> bool:
        now = time.perf_counter()
        if done == 1 or not self.loops:
            self.loops.append(Loop(total, done))
            self._first_end = now
        loop = self.loops[-1]
        loop.done, loop.after_first_s = done, now - self._first_end
        return done >= 1 + self.timed_steps


@dataclass(frozen=True)
class ShapeEstimate:
    """The calibrated time of one shape of run.

    Attributes:
        run: the run that was calibrated (its swept values name the shape).
        runs: the sweep's runs of this shape.
        status: the calibration run's status (``ok``, ``diverged``, ``failed``).
        message: its message (why it failed).
        calibration_s: W, the calibration run's wall time (s).
        loops: the loops it timed.
    """

    run: RunSpec
    runs: int
    status: str
    message: str
    calibration_s: float
    loops: tuple[Loop, ...]

    @property
    def per_run_s(self) -> float:
        """W + sum_l (N_l - n_l) s_l: the estimated seconds of one run of this shape."""
        return self.calibration_s + sum(loop.skipped_s for loop in self.loops)


def shapes(runs: list[RunSpec]) -> dict[str, list[RunSpec]]:
    """The runs grouped by shape (their spec without the seed), in the sweep's order."""
    grouped: dict[str, list[RunSpec]] = {}
    for run in runs:
        shape = canonical_json({key: value for key, value in run.spec.items() if key != "seed"})
        grouped.setdefault(shape, []).append(run)
    return grouped


def calibrate(run: RunSpec, runs: int) -> ShapeEstimate:
    """Run ``run`` with every training loop cut to a few timed steps (see the module)."""
    timer = LoopTimer()
    with reporting(timer):
        outcome = compute(run)
    return ShapeEstimate(
        run, runs, outcome.status, outcome.message, outcome.wall_time_s, tuple(timer.loops)
    )


@dataclass(frozen=True)
class Apart:
    """What a call in a process of its own (``run_apart``) left.

    Attributes:
        result: the call's return value, None when the process died before it returned.
        exitcode: the process's exit code (negative: killed by that signal).
        peak_mb: the process's peak resident memory (MiB; None when it could not be read).
        seconds: how long the process ran (s).
    """

    result: Any
    exitcode: int
    peak_mb: float | None
    seconds: float

    def death(self) -> str:
        """How the process ended without a result: its signal or its exit code."""
        if self.exitcode == -signal.SIGKILL:
            return "killed by signal 9 (SIGKILL, as the out-of-memory killer sends)"
        if self.exitcode < 0:
            return f"killed by signal {-self.exitcode}"
        return f"exit code {self.exitcode}"


def _call_and_send(pipe: Connection, target: Callable[..., Any], args: tuple[Any, ...]) -> None:
    pipe.send(target(*args))


def process_peak_mb(pid: int) -> float | None:
    """The peak resident memory of a live process so far (MiB; Linux ``VmHWM``), else None."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    for line in status.splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return None


def run_apart(target: Callable[..., Any], *args: Any) -> Apart:
    """``target(*args)`` in a fresh (spawned) process; its peak memory is read every second
    while it runs, so a process killed for memory still has one."""
    start = time.perf_counter()
    spawn = multiprocessing.get_context("spawn")
    receive, send = spawn.Pipe(duplex=False)
    child = spawn.Process(target=_call_and_send, args=(send, target, args))
    child.start()
    send.close()  # this process's copy: the pipe reads EOF once the child has exited
    peak = None
    result = None
    while not receive.poll(1.0):
        peak = process_peak_mb(child.pid or 0) or peak
    with contextlib.suppress(EOFError):  # EOF: the child died without a result
        result = receive.recv()
    child.join()
    return Apart(result, child.exitcode or 0, peak, time.perf_counter() - start)


def _calibrated(run: RunSpec, runs: int, one_thread: bool) -> tuple[ShapeEstimate, float]:
    """``calibrate(run, runs)`` and this process's peak memory after it (MiB)."""
    if one_thread:
        from phbench.sweep.executors import limit_threads

        limit_threads()
    shape = calibrate(run, runs)
    return shape, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def calibrate_apart(
    run: RunSpec, runs: int, one_thread: bool
) -> tuple[ShapeEstimate | None, Apart]:
    """``calibrate(run, runs)`` in a process of its own (``run_apart``; under the pool
    workers' one-thread limits with ``one_thread``): the shape (None when the process died)
    and the process, its peak memory the process's own when it finished."""
    process = run_apart(_calibrated, run, runs, one_thread)
    if process.result is None:
        return None, process
    shape, own_peak = process.result
    return shape, replace(process, peak_mb=own_peak)


def shape_text(run: RunSpec) -> str:
    """A shape's name: the run's swept values without its seed."""
    return swept_text(run).rsplit(" seed=", 1)[0]


@dataclass(frozen=True)
class Calibration:
    """One shape calibrated in a process of its own (``calibrate_apart``).

    Attributes:
        label: the shape's swept values (``shape_text``).
        runs: the sweep's runs of this shape.
        shape: the estimate, None when the process died.
        process: the process.
    """

    label: str
    runs: int
    shape: ShapeEstimate | None
    process: Apart

    @property
    def durations(self) -> list[float]:
        """The estimated seconds of each run of the shape; none when the process died or the
        calibration run failed (such a shape counts in no total)."""
        if self.shape is None or self.shape.status == "failed":
            return []
        return [self.shape.per_run_s] * self.runs


def calibrate_shapes(groups: Iterable[list[RunSpec]], one_thread: bool) -> Iterator[Calibration]:
    """Each group of runs of one shape (``shapes``) calibrated apart, its first run for all."""
    for members in groups:
        shape, process = calibrate_apart(members[0], len(members), one_thread)
        yield Calibration(shape_text(members[0]), len(members), shape, process)


def schedule(durations: list[float], workers: int) -> float:
    """The wall time (s) of runs of these durations on ``workers`` workers, each run given
    to the first free worker, longest first."""
    finish = [0.0] * max(1, workers)
    for duration in sorted(durations, reverse=True):
        heapq.heapreplace(finish, finish[0] + duration)
    return max(finish)
