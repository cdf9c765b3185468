"""One line per run of the certificate tables: what is guaranteed and whether it held."""

from __future__ import annotations

import pandas as pd

#: (check, model) -> column of the summary, in order.
SUMMARY: dict[tuple[str, str], str] = {
    ("strict_minimum", "true"): "strict min",
    ("equilibrium_offset", "true"): "z_d offset",
    ("damping_min", "design"): "min K",
    ("eps", "true"): "eps",
    ("xi", "true"): "xi",
    ("eps_diss", "design"): "eps_diss",
    ("bound", "true"): "bound r",
    ("certified_fraction", "true"): "certified share of D",
    ("held_fraction", "true"): "held",
    ("counterexamples", "true"): "counterexamples",
}


def summary_table(certificates: pd.DataFrame) -> pd.DataFrame:
    """run_id -> the ``SUMMARY`` values (NaN where a run lacks a check); runs without
    passivity structure keep one column ``note``."""
    keyed = certificates.assign(
        key=list(zip(certificates["check"], certificates["model"], strict=True))
    )
    chosen = keyed[keyed["key"].isin(list(SUMMARY))]
    wide = chosen.pivot_table(index="run_id", columns="key", values="value", aggfunc="first")
    wide = wide.reindex(columns=list(SUMMARY)).rename(columns=SUMMARY)
    notes = certificates[certificates["check"] == "passivity"].set_index("run_id")["note"]
    wide = wide.reindex(sorted(set(certificates["run_id"])))
    wide["note"] = notes.reindex(wide.index).fillna("")
    return wide
