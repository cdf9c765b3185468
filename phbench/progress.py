"""Progress of the training loops inside a run: where a long optimization reports its steps.

The loops of the lower floors (``phbench.policy.training.train_policy``: one report per
optimizer step; ``phbench.models.training.fit``: one per epoch) call ``report_step(done,
total, loss)``. It goes to every sink installed for the time of the run (``reporting``;
the innermost first), and to nowhere when none is, so the loops know nothing about
terminals, logs or workers. ``phbench.sweep.run_progress`` installs the sink of a sweep's
runs; ``phbench.sweep.estimate`` one that times a few steps of each loop and then asks the
loop to end (a sink that returns True), which the loop does at once.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Protocol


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
