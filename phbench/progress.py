"""Progress of the training loops inside a run: where a long optimization reports its steps.

The loops of the lower floors (``phbench.policy.training.train_policy``: one report per
optimizer step; ``phbench.models.training.fit``: one per epoch) call ``report_step(done,
total, loss)``. It goes to the sink that the caller installed for the time of the run
(``reporting``), and to nowhere when none is installed, so the loops know nothing about
terminals, logs or workers. ``phbench.sweep.run_progress`` installs the sink of a sweep's
runs.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Protocol


class StepSink(Protocol):
    """Receives the steps of the loop that runs now: ``done`` of ``total`` steps, the
    loop's latest loss."""

    def __call__(self, done: int, total: int, loss: float) -> None: ...


_SINK: ContextVar[StepSink | None] = ContextVar("phbench_step_sink", default=None)


@contextmanager
def reporting(sink: StepSink) -> Iterator[None]:
    """Send the steps of every loop run inside the ``with`` block to ``sink``."""
    token = _SINK.set(sink)
    try:
        yield
    finally:
        _SINK.reset(token)


def report_step(done: int, total: int, loss: float) -> None:
    """A loop finished step ``done`` of ``total`` with ``loss``; to the installed sink."""
    sink = _SINK.get()
    if sink is not None:
        sink(done, total, loss)
