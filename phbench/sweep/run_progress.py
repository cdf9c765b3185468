"""Progress inside a run: a log line per finished phase of a long run, from any worker.

The worker that executes a run names it for the time of the run (``running``); a kind whose
runs have phases (``policy``, ``colearn``) asks ``phase_progress`` for a reporter and hands
it to the loop, which calls it after each phase. Each call prints one line to the worker's
stderr, which is the terminal for this process and the process pool, and the worker's log
on Dask:

    run 3f2a9c01 seed=0 [2/3] theta    loss  0.0012345   elapsed   61.2 s   left ~  98.0 s

The time left is the mean time per finished phase times the phases left. Outside a run
(no ``running``), lines carry no run label.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from phbench.colearn.progress import PhaseProgress

_CURRENT_RUN: ContextVar[str] = ContextVar("phbench_current_run", default="")


@contextmanager
def running(label: str) -> Iterator[None]:
    """Name the run this worker executes (``run <id> <swept values>``) until it ends."""
    token = _CURRENT_RUN.set(label)
    try:
        yield
    finally:
        _CURRENT_RUN.reset(token)


def phase_progress(phases: int, iterations: int) -> PhaseProgress:
    """A reporter for a run of ``phases`` phases over ``iterations`` outer iterations,
    its lines labelled with the current run."""
    label = _CURRENT_RUN.get()
    return PhaseProgress(phases, iterations, prefix=f"{label} " if label else "")
