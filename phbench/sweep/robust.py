"""Policies of finished runs scored over drawn plants, rebuilt from the store
(``phbench robust``).

For a finished ``policy`` or ``colearn`` run (``phbench.sweep.certificates.stored_run``:
its options, plant, task, backend and stored parameters), the policy is scored over
``plants`` plants drawn from the system's distribution, one per test state, with u computed
on the run's design model, exactly as option ``robust_plants`` does at the end of a run
(``phbench.policy.evaluation.evaluate_on_sampled_plants``, on the run's own backend and
test settings), and written into the run's folder as the ``robust_episodes`` table.
"""

from __future__ import annotations

import functools
from pathlib import Path

import pandas as pd

from phbench.policy.evaluation import evaluate_on_sampled_plants
from phbench.sweep.certificates import for_each_run, stored_run
from phbench.sweep.store import Store

TABLE = "robust_episodes"


def score_run(store: Store, run_id: str, plants: int) -> pd.DataFrame:
    """Score one finished run's policy over ``plants`` drawn plants and store the table."""
    run = stored_run(store, run_id)
    controller, params, plant, design = run.closed_loop(run.backend)
    table = evaluate_on_sampled_plants(
        controller,
        params,
        plant,
        run.task,
        model=design,
        count=plants,
        horizon=run.options.eval_horizon,
        dt=run.options.eval_dt,
    )
    table = table.assign(run_id=run_id)[["run_id", *table.columns]]
    store.add_table(run_id, TABLE, table)
    return table


def score_folder(folder: Path, plants: int, force: bool = False) -> dict[str, pd.DataFrame | str]:
    """``robust_episodes`` of every finished run under ``folder`` (a sweep folder or one
    run's folder): run_id -> its table, or why it has none. Stored tables are kept unless
    ``force``."""
    return for_each_run(folder, TABLE, functools.partial(score_run, plants=plants), force)
