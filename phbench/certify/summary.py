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
#: the checks whose note becomes the run's ``note``: no passivity structure, no strict
#: minimum, or a certified share estimated over quasi-random states
NOTED = ("passivity", "certified_fraction")


def summary_table(certificates: pd.DataFrame) -> pd.DataFrame:
    """run_id -> the ``SUMMARY`` values (NaN where a run lacks a check) and ``note`` (the
    first non-empty note of the ``NOTED`` checks, else "")."""
    keyed = certificates.assign(
        key=list(zip(certificates["check"], certificates["model"], strict=True))
    )
    chosen = keyed[keyed["key"].isin(list(SUMMARY))]
    wide = chosen.pivot_table(index="run_id", columns="key", values="value", aggfunc="first")
    wide = wide.reindex(columns=list(SUMMARY)).rename(columns=SUMMARY)
    noted = certificates[certificates["check"].isin(NOTED) & (certificates["note"] != "")]
    notes = noted.groupby("run_id")["note"].first()
    wide = wide.reindex(sorted(set(certificates["run_id"])))
    wide["note"] = notes.reindex(wide.index).fillna("")
    return wide


def sample_sizes(table: pd.DataFrame) -> str:
    """What one run's certificate table was computed over, in words: the (state, time)
    samples of its maxima and the states of its sublevel sets."""
    samples = dict(zip(table["check"], table["samples"], strict=True))
    notes = dict(zip(table["check"], table["note"], strict=True))
    if "xi" not in samples:
        return "no passivity structure"
    maxima = f"maxima over {samples['xi']} (state, time) samples"
    if "certified_level" not in samples:
        return f"{maxima}; {notes['certified_fraction']}"
    lattice = f"share over a lattice of {samples['certified_level']} states"
    return f"{maxima}; certified {notes['certified_fraction'] or lattice}"
