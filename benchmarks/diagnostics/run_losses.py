"""One run's training losses at every step: where the training of a failed run went wrong.

The run that ``CONFIG --where COLUMN=VALUE ...`` selects is computed in this process as a
sweep's worker computes it (``phbench.sweep.worker.compute``, nothing stored), with a step
sink (``phbench.progress.reporting``) that keeps each training loop's loss after every
step. A run records its losses only when it ends ok; this keeps them for a run that fails.
Rows: every ``--every``-th step of each loop and every step whose loss is not finite, with
``loop`` (the loops in the order they ran), ``step``, ``loss`` and ``running_min`` (the
least finite loss of the loop so far). The notes give the run's status and message, and
per loop its first and least loss and its first step with a loss that is not finite.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from benchmarks.harness import benchmark_parser, run_named, selected_run, start
from phbench.progress import reporting
from phbench.sweep.worker import compute

NAME = "run-losses"


class LossLog:
    """A step sink that keeps (loop, step, loss) for every step; a step count that starts
    again at 1 is the next loop."""

    def __init__(self) -> None:
        self.steps: list[tuple[int, int, float]] = []

    def __call__(self, done: int, total: int, loss: float) -> None:
        loop = self.steps[-1][0] if self.steps else 0
        if self.steps and done <= self.steps[-1][1]:
            loop += 1
        self.steps.append((loop, done, float(loss)))

    def rows(self, every: int) -> list[dict[str, Any]]:
        """Every ``every``-th step of each loop, its first and last, and every step whose
        loss is not finite (see the module)."""
        rows, least, last = [], math.inf, {}
        for loop, step, _ in self.steps:
            last[loop] = step
        for loop, step, loss in self.steps:
            least = math.inf if step == 1 else least
            least = min(least, loss) if math.isfinite(loss) else least
            if step == 1 or step % every == 0 or step == last[loop] or not math.isfinite(loss):
                rows.append({"loop": loop, "step": step, "loss": loss, "running_min": least})
        return rows

    def summary(self) -> list[str]:
        """Per loop: its first and least finite loss, its first non-finite step."""
        lines = []
        for loop in sorted({loop for loop, _, _ in self.steps}):
            losses = [(step, loss) for index, step, loss in self.steps if index == loop]
            finite = [loss for _, loss in losses if math.isfinite(loss)]
            bad = next((step for step, loss in losses if not math.isfinite(loss)), None)
            least = f"{min(finite):.4g}" if finite else "none"
            lines.append(
                f"loop {loop}: {len(losses)} steps, first loss {losses[0][1]:.4g}, least "
                f"finite {least}, first non-finite step {bad if bad is not None else 'none'}"
            )
        return lines


def main(argv: Sequence[str] | None = None) -> None:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0], run=True)
    parser.add_argument("--every", type=int, default=10, help="keep every N-th step")
    invocation = start(parser, argv)
    args = invocation.args
    if args.every < 1:
        raise SystemExit(f"error: --every {args.every}: expected a count >= 1")
    run = selected_run(args.config, args.where)
    log = LossLog()
    with reporting(log):
        outcome = compute(run)
    rows = log.rows(args.every)
    if not rows:
        raise SystemExit(f"error: {run_named(args.config, args.where, run)} ran no training loop")
    invocation.write(
        NAME, "One run's training losses", rows, list(rows[0]),
        f"{run_named(args.config, args.where, run)}: status {outcome.status}"
        + (f" ({outcome.message})" if outcome.message else ""),
        *log.summary(),
    )  # fmt: skip


if __name__ == "__main__":
    main()
