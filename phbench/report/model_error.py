"""How wrong each group's final learned model is, on the data its policy meets.

A co-learning run records, after its last phase, the final design model and the warm-up
one on the same true-plant data (``phbench.policy.records``, phase ``final``): the
step-excited trajectories (``step``) and the closed loop of the final policy (``policy``).
Per run this module keeps the final model's errors there (model ``final``):

- ``err_policy``, ``err_step``: ``err_mean``, the paper's relative error Err(t) =
  ||z - z_hat|| / ||z + z_hat|| of the model replayed open loop under the recorded inputs,
  averaged over the record horizon and its trajectories (dimensionless);
- ``derivative_policy``: ``derivative_error``, the mean of ||zdot - f_theta(z, u)||^2 over
  the closed-loop samples (units of zdot^2);

and reports them per group as ``phbench.report.metrics`` does: the mean over the group's
runs (one per seed) with its 95 % interval by bootstrap over runs.
"""

from __future__ import annotations

import pandas as pd

from phbench.errors import PhbenchError
from phbench.report.data import Results
from phbench.report.metrics import PREFIX, markdown_metrics, metrics_table

#: summary name -> (distribution, column of the ``model_error`` table)
ERRORS: dict[str, tuple[str, str]] = {
    "err_policy": ("policy", "err_mean"),
    "err_step": ("step", "err_mean"),
    "derivative_policy": ("policy", "derivative_error"),
}
NAMES = list(ERRORS)


def with_model_errors(results: Results) -> Results:
    """``results`` whose ``runs`` table has only the ``metric.`` columns of ``ERRORS``."""
    errors = results.table("model_error")
    if errors is None or "final" not in set(errors.get("phase", ())):
        raise PhbenchError(
            f"{results.folder}: no co-learning run recorded its final model (model_error)"
        )
    final = errors[(errors["phase"] == "final") & (errors["model"] == "final")]
    runs = results.runs.drop(columns=[c for c in results.runs if c.startswith(PREFIX)])
    for name, (distribution, column) in ERRORS.items():
        rows = final[final["distribution"] == distribution].set_index("run_id")[column]
        runs[PREFIX + name] = runs["run_id"].map(rows)
    return Results(results.folder, results.tables | {"runs": runs}, results.swept)


def model_error_table(results: Results, by: list[str], **bootstrap: int) -> pd.DataFrame:
    """One row per group: seeds, runs and the mean [95 % CI] of each of ``NAMES``."""
    return metrics_table(with_model_errors(results), by, **bootstrap)


def markdown_model_error(table: pd.DataFrame, by: list[str]) -> str:
    """The table in Markdown with its caption."""
    note = (
        "The final learned model of each run on true-plant data: `err_policy` and `err_step`, "
        "the mean relative error Err(t) = ||z - ẑ|| / ||z + ẑ|| of the model replayed open "
        "loop on the final policy's closed loop and on step-excited trajectories; "
        "`derivative_policy`, the mean ||ż - f(z, u)||² on the closed loop. Means over the "
        "runs (one per seed) with 95 % intervals by bootstrap over runs."
    )
    return markdown_metrics(table, by, NAMES, note)
