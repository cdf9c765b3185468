"""One run's training losses at every step: where the training of a failed run went wrong.

The run that ``CONFIG --where COLUMN=VALUE ...`` selects is computed in this process as a
sweep's worker computes it (``phbench.sweep.worker.compute``, nothing stored), with a step
sink (``phbench.progress.reporting``) that keeps each training loop's loss after every
step. A run records its losses only when it ends ok; this keeps them for a run that fails.
Rows: the first, every ``--every``-th and the last step of each loop, and every step whose
loss is not finite, with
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
    """A step sink that keeps every loop's losses in step order (``loops[k][i]``: loop k's
    loss after step i + 1); a step count that starts again is the next loop."""

    def __init__(self) -> None:
        self.loops: list[list[float]] = []

    def __call__(self, done: int, total: int, loss: float) -> None:
        if not self.loops or done <= len(self.loops[-1]):
            self.loops.append([])
        self.loops[-1].append(float(loss))

    def rows(self, every: int) -> list[dict[str, Any]]:
        """The rows of the module: the kept steps of each loop with the least finite loss so
        far."""
        rows = []
        for loop, losses in enumerate(self.loops):
            least = math.inf
            for step, loss in enumerate(losses, start=1):
                least = min(least, loss) if math.isfinite(loss) else least
                kept = step in (1, len(losses)) or step % every == 0 or not math.isfinite(loss)
                if kept:
                    rows.append({"loop": loop, "step": step, "loss": loss, "running_min": least})
        return rows

    def summary(self) -> list[str]:
        """Per loop: its first and least finite loss, its first non-finite step."""
        lines = []
        for loop, losses in enumerate(self.loops):
            finite = [loss for loss in losses if math.isfinite(loss)]
            bad = [step for step, loss in enumerate(losses, 1) if not math.isfinite(loss)]
            least = f"{min(finite):.4g}" if finite else "none"
            lines.append(
                f"loop {loop}: {len(losses)} steps, first loss {losses[0]:.4g}, least "
                f"finite {least}, first non-finite step {bad[0] if bad else 'none'}"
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
