"""The archived policies scored again under the current evaluation on the true plant.

For every finished ``policy`` and ``colearn`` run of the ``--folders`` (archive stores), the
stored policy is rebuilt (``phbench.experiments.stored_runs.stored_run``) and evaluated as a
run now evaluates it (``phbench.policy.evaluation.evaluate_controller``: its own test states,
horizon and step, K*(t, z) with its time input held at the training horizon, every episode
again at half the step). One row per run: its stored success rate and mean effort
(``effort_u2`` = int_0^T |u|^2 dt) beside the new ones, the success rate at half the step and
whether halving the step flags it (``evaluation.step_dependent``). No training is repeated.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from benchmarks.harness import benchmark_parser, start
from phbench.errors import PhbenchError
from phbench.experiments.stored_runs import stored_run
from phbench.policy import evaluation
from phbench.sweep.store import Store

NAME = "archive-reevaluation"


def variant_of(options: Any) -> str:
    """The options that tell a folder's runs apart, as text."""
    parts = [f"paradigm={getattr(options, 'paradigm', 'exact')}"]
    if options.controller == "oes":
        parts.append(f"damping={options.damping}")
    return " ".join(parts)


def reevaluate(store: Store, run_id: str) -> dict[str, Any]:
    """One row: the run's stored episodes against its policy evaluated now."""
    began = time.perf_counter()
    run = stored_run(store, run_id)
    controller, params, plant, design = run.closed_loop(run.backend)
    options = run.options
    episodes = evaluation.evaluate_controller(
        controller, params, plant, run.task, model=design, count=options.test,
        horizon=options.eval_horizon, dt=options.eval_dt,
    )  # fmt: skip
    folder = store.run_folder(run_id)
    stored = pd.read_parquet(folder / "episodes.parquet")
    summary = evaluation.summarize(episodes)
    return {
        "folder": store.root.name,
        "run_id": run_id,
        "controller": options.controller,
        "variant": variant_of(options),
        "seed": int(pd.read_parquet(folder / "runs.parquet")["seed"].iloc[0]),
        "stored_success": float(stored["success"].mean()),
        "success": summary["success_rate"],
        "success_half_step": float(episodes["success_half_step"].mean()),
        "stored_effort_u2": float(stored["effort_u2"].mean()),
        "effort_u2": summary["effort_u2"],
        "step_effort_change": summary["step_effort_change"],
        "flagged": evaluation.step_dependent(summary),
        "seconds": time.perf_counter() - began,
    }


def folder_rows(folder: Path) -> list[dict[str, Any]]:
    """The rows of the folder's finished runs; a run kind without a controller is skipped."""
    store, rows = Store(folder), []
    for run_id, status in sorted(store.finished().items()):
        if status != "ok":
            continue
        try:
            rows.append(reevaluate(store, run_id))
        except PhbenchError as error:
            print(f"{folder.name} {run_id}: skipped ({error})", file=sys.stderr)
        else:
            print(" ".join(f"{key}={value}" for key, value in rows[-1].items()), flush=True)
    return rows


def main(argv: Sequence[str] | None = None) -> None:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0])
    parser.add_argument("--folders", nargs="+", type=Path, required=True)
    invocation = start(parser, argv)
    rows = [row for folder in invocation.args.folders for row in folder_rows(folder)]
    if not rows:
        raise SystemExit("error: --folders: no finished policy or colearn run in them")
    invocation.write(
        NAME, "Archived policies under the current evaluation", rows, list(rows[0]),
        "stored: the archived run's episodes (time input of K*(t, z) unbounded, one "
        "integration); now: the same policy, test states and step with the time input held at "
        "the training horizon; half step: the same at eval_dt / 2",
        f"flagged: halving the step moves the success rate by more than "
        f"{evaluation.STEP_SUCCESS_TOLERANCE:.0%} or the mean effort by more than "
        f"{evaluation.STEP_EFFORT_TOLERANCE:.0%}",
    )  # fmt: skip


if __name__ == "__main__":
    main()
