"""The archived policies scored again under the current evaluation on the true plant.

For every finished ``policy`` and ``colearn`` run of the archive folders named, the stored
policy is rebuilt (``phbench.experiments.stored_runs.stored_run``: its options, plant, task,
backend, design model and parameters) and evaluated as a run now evaluates it
(``phbench.policy.evaluation.evaluate_controller``, the run's own test states, horizon and
step): K*(t, z) with its time input held at the training horizon, and every episode
integrated again at half the step. One row per run: its stored success rate and mean
effort beside the new ones, the success rate at half the step, and the changes that flag
a run (``phbench.policy.evaluation.step_dependent``). The training is not repeated: a run
whose training the fixes change needs its sweep rerun.

Usage::

    python -m benchmarks.archive_reevaluation [--folders evidence/two_link-oes-ebpbc ...]
        [--out benchmarks/results]

writes ``<out>/archive-reevaluation-<YYYY-MM-DD>-<host>.csv`` and a ``.md`` beside it.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from benchmarks.common import provenance, write_results
from phbench.errors import PhbenchError
from phbench.experiments.stored_runs import stored_run
from phbench.policy.evaluation import (
    STEP_EFFORT_TOLERANCE,
    STEP_SUCCESS_TOLERANCE,
    evaluate_controller,
    step_dependent,
    summarize,
)
from phbench.sweep.store import Store

BENCHMARK = "archive-reevaluation"
COLUMNS = (
    "folder",
    "run_id",
    "controller",
    "variant",
    "seed",
    "stored_success",
    "success",
    "success_half_step",
    "stored_effort_u2",
    "effort_u2",
    "step_effort_change",
    "flagged",
    "seconds",
)


def variant_of(options: Any) -> str:
    """The options that tell a folder's runs apart, as text."""
    parts = [f"paradigm={getattr(options, 'paradigm', 'exact')}"]
    if options.controller == "oes":
        parts.append(f"damping={options.damping}")
    return " ".join(parts)


def reevaluate(store: Store, run_id: str) -> dict[str, Any]:
    """One row: the run's stored episodes against its policy evaluated now."""
    start = time.perf_counter()
    run = stored_run(store, run_id)
    controller, params, plant, design = run.closed_loop(run.backend)
    options = run.options
    episodes = evaluate_controller(
        controller,
        params,
        plant,
        run.task,
        model=design,
        count=options.test,
        horizon=options.eval_horizon,
        dt=options.eval_dt,
    )
    stored = pd.read_parquet(store.run_folder(run_id) / "episodes.parquet")
    summary = summarize(episodes)
    return {
        "folder": store.root.name,
        "run_id": run_id,
        "controller": options.controller,
        "variant": variant_of(options),
        "seed": run.seed,
        "stored_success": float(stored["success"].mean()),
        "success": summary["success_rate"],
        "success_half_step": float(episodes["success_half_step"].mean()),
        "stored_effort_u2": float(stored["effort_u2"].mean()),
        "effort_u2": summary["effort_u2"],
        "step_effort_change": summary["step_effort_change"],
        "flagged": step_dependent(summary),
        "seconds": time.perf_counter() - start,
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folders", nargs="+", type=Path, required=True)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = parser.parse_args(argv)
    machine = provenance()
    rows = []
    for folder in args.folders:
        store = Store(folder)
        for run_id, status in sorted(store.finished().items()):
            if status != "ok":
                continue
            try:
                row = reevaluate(store, run_id)
            except PhbenchError as error:  # a run kind without a controller
                print(f"{folder.name} {run_id}: skipped ({error})", file=sys.stderr)
                continue
            print(" ".join(f"{key}={row[key]}" for key in COLUMNS), flush=True)
            rows.append(row)
    command = "python -m benchmarks.archive_reevaluation " + shlex.join(sys.argv[1:])
    notes = (
        f"command: `{command}`\n\nStored: the archived run's episodes (time input of "
        "K*(t, z) unbounded, one integration). Now: the same policy, test states and step "
        "with the time input held at the training horizon; half step: the same at "
        f"eval_dt / 2. Flagged: halving the step moves the success rate by more than "
        f"{STEP_SUCCESS_TOLERANCE:.0%} or the mean effort by more than "
        f"{STEP_EFFORT_TOLERANCE:.0%}."
    )
    title = "Archived policies under the current evaluation"
    print(write_results(args.out, BENCHMARK, machine, rows, COLUMNS, title, notes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
