"""The stability-certificate section of ``report.md``: one row per run that has one."""

from __future__ import annotations

import pandas as pd

from phbench.certify.summary import summary_table
from phbench.report.data import Results, groups

SUCCESS = "metric.success_rate"
EXPLANATION = (
    "Per run (`phbench certify`, docs/certificates.md): xi is Theorem 1's residual on the "
    "true plant and eps_diss Assumption A5's on the design model (maxima over the domain D, "
    "the task's initial-state box, and t in [0, T]); bound r = sqrt((xi + eps_diss) / rho); "
    "held: the share of test episodes that enter the bound's sublevel set of H_d and stay; "
    "counterexamples: episodes that start in the certified sublevel set and end outside it; "
    "success: the run's measured success rate on the true plant.\n"
)


def certificate_summary(results: Results, by: list[str]) -> pd.DataFrame | None:
    """One row per run that has a certificate (index: run id), sorted by group: its group's
    label, the columns of ``phbench.certify.summary.summary_table`` and the run's success
    rate before the last (the note); None when no run has one."""
    certificates = results.table("certificates")
    if certificates is None or certificates.empty:
        return None
    summary = summary_table(certificates)
    label = {run_id: group.label for group in groups(results, by) for run_id in group.run_ids}
    summary.insert(0, "group", [label.get(run_id, "") for run_id in summary.index])
    runs = results.runs.set_index("run_id")
    if SUCCESS in runs:
        success = runs[SUCCESS].reindex(summary.index)
        summary.insert(len(summary.columns) - 1, "success", success)  # before the note
    return summary.sort_values("group")


def certificate_section(results: Results, by: list[str]) -> list[str]:
    """Markdown lines of the section, none when no run has a certificate."""
    summary = certificate_summary(results, by)
    if summary is None:
        return []
    header = ["group", "run", *summary.columns[1:]]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for run_id, row in summary.iterrows():
        cells = [
            str(row["group"]),
            f"`{run_id}`",
            *(cell_text(row[c]) for c in summary.columns[1:]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return ["## Stability certificates", "", *lines, "", EXPLANATION]


def cell_text(value: object) -> str:
    """A cell of the section's table: a float at 3 significant digits ("" for NaN)."""
    if isinstance(value, float):
        return "" if pd.isna(value) else f"{value:.3g}"
    return str(value)
