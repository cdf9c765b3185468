"""A one-line-per-phase progress display for co-learning runs (written to stderr).

Each finished phase prints ``[k/K] phase   loss L   elapsed E s   left ~R s`` where the
time left is extrapolated from the mean time per finished phase. A run without outer
iterations (a ``policy`` run: one phase) has no ``[k/K]``, a last phase no ``left``, and a
phase that trained nothing (a controller whose every parameter is a constant; loss None)
says ``nothing to train`` in place of its loss.
"""

from __future__ import annotations

import sys
import time
from typing import Protocol, TextIO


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
