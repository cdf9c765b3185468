"""A one-line-per-phase progress display for co-learning runs (written to stderr).

Each finished phase prints ``[k/K] phase   loss L   elapsed E s   left ~R s`` where the
time left is extrapolated from the mean time per finished phase.
"""

from __future__ import annotations

import sys
import time
from typing import Protocol, TextIO


class Reporter(Protocol):
    """Called after each phase with its name, the outer iteration and its final loss."""

    def __call__(self, phase: str, iteration: int, loss: float) -> None: ...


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

    def __call__(self, phase: str, iteration: int, loss: float) -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.start
        left = elapsed / self.done * max(self.phases - self.done, 0)
        print(
            f"{self.prefix}[{iteration}/{self.iterations}] {phase:8s} loss {loss:11.5g}   "
            f"elapsed {elapsed:7.1f} s   left ~{left:6.1f} s",
            file=self.stream,
            flush=True,
        )
