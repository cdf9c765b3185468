"""The paper's claims against the archive: one row per claim, our paired result and a verdict.

Claims are listed in a UTF-8 YAML file (``phbench.input_files.read_yaml``), a list of entries:

- ``kind: compare``: a paired comparison (``phbench.report.compare``) in ``folder`` of
  ``compare: COLUMN=A,B`` on ``metric`` (``effort_u2``, ``terminal_error`` or
  ``success_rate``), in the group ``where: {COLUMN: VALUE, ...}`` (``by`` the where
  columns). ``expect: better|worse`` is the seed's direction for A against B. Verdict:
  ``reproduced`` when our 95 % verdict is the seed's direction, ``opposite`` when it is the
  other, ``not reproduced`` when we find no difference at 95 %. Ours: the ratio A / B with
  its 95 % interval and the seeds (for the success rate, the difference A - B in
  percentage points);
- ``kind: success``: the success rate of the runs in ``folder`` (``where`` as above)
  against ``at_least``: ``reproduced`` when the mean success rate reaches it, else
  ``not reproduced``. Ours: the rate with its 95 % interval over seeds, then test states;
- ``kind: below``: a summary metric of the runs in ``folder`` (``metric``, a ``metric.*``
  column of the runs table, e.g. a model's ``err_final``; ``where`` as above) against
  ``level``: ``reproduced`` when the upper end of its 95 % interval over seeds lies below
  the level, else ``not reproduced``. Ours: the mean with its interval and the seeds;
- ``kind: best``: the value ``expect`` of ``column`` (e.g. ``rho``) gives the highest success
  rate among the column's values in ``folder`` (``where`` as above). Ours: the value with
  the highest mean success, and the paired difference in percentage points (95 % interval,
  seeds) between ``expect`` and the best other value. Verdict: ``reproduced`` when
  ``expect`` beats that value at 95 %, ``opposite`` when it loses, ``not reproduced``
  when we find no difference at 95 %;
- ``kind: pending``: not in the archive yet; ``reason`` says why.

Every entry has ``claim`` (the text) and ``seed`` (the seed's number or statement). Beside
the verdict, the seed reliability of the runs the claim reads
(``phbench.report.reliability``): for a comparison each side's runs that reached the
success level, of all its runs (``oes 3/3; eb_pbc 2/3 (seed 2 below)``), for a success
claim the group's, for ``best`` the compared values'; none for a model metric (``below``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from phbench.errors import PhbenchError
from phbench.input_files import read_yaml
from phbench.report.bootstrap import RESAMPLES
from phbench.report.compare import CompareSpec, comparison, parse_compare, side_text
from phbench.report.data import (
    Results,
    load_results,
    resolve_column,
    shared_loads,
    short_name,
    value_text,
)
from phbench.report.metrics import metrics_table
from phbench.report.reliability import count_text
from phbench.report.tables import METRICS, comparison_table

KINDS = ("compare", "success", "below", "best", "pending")
#: compared metrics that are rates: shown as a difference in percentage points
RATE_METRICS = frozenset(metric.name for metric in METRICS if metric.rate)


def read_claims(path: Path) -> list[dict[str, Any]]:
    """The claim entries of a YAML file, checked for their keys."""
    entries = read_yaml(path, "claims")
    if not isinstance(entries, list):
        raise PhbenchError(f"{path}: expected a list of claims")
    for number, entry in enumerate(entries, 1):
        if not isinstance(entry, dict) or entry.get("kind") not in KINDS:
            raise PhbenchError(f"{path}: claim {number}: kind must be one of {', '.join(KINDS)}")
        for key in ("claim", "seed"):
            if key not in entry:
                raise PhbenchError(f"{path}: claim {number}: missing key {key!r}")
    return entries


class _Tables:
    """The tables that the claims of one file are checked on, each computed once: several
    claims read one table (a metric each of one comparison, a group each of one ``by``).
    It lives for one ``markdown_claims`` call; the checks select rows from the shared
    frames and never modify them."""

    def __init__(self, root: Path, resamples: int) -> None:
        self.root, self.resamples = root, resamples
        self._memo: dict[tuple[Any, ...], pd.DataFrame] = {}

    def results(self, folder: str) -> Results:
        """The results of ``folder`` (under the root)."""
        return load_results(self.root / folder)

    def comparison(self, folder: str, by: list[str], spec: CompareSpec) -> pd.DataFrame:
        """``comparison`` of ``spec`` in ``folder`` by ``by``."""
        key = ("comparison", folder, tuple(by), spec)
        return self._once(
            key, lambda: comparison(self.results(folder), by, spec, resamples=self.resamples)
        )

    def groups(
        self, folder: str, table_of: Callable[..., pd.DataFrame], by: list[str]
    ) -> pd.DataFrame:
        """``table_of(results, by, resamples=...)`` of ``folder`` (one row per group)."""
        key = (table_of, folder, tuple(by))
        return self._once(key, lambda: table_of(self.results(folder), by, resamples=self.resamples))

    def _once(self, key: tuple[Any, ...], make: Callable[[], pd.DataFrame]) -> pd.DataFrame:
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]


#: (ours, the seed reliability, the verdict) of one claim
Checked = tuple[str, str, str]
NO_RELIABILITY = "–"


def _group_reliability(row: Any) -> str:
    """``3/5 (seeds 1, 4 below)``: a comparison-table row's runs at the success level."""
    return count_text(int(row["reliable_runs"]), int(row["runs"]), row["seeds_below"])


def _where(results: Any, entry: dict[str, Any]) -> dict[str, str]:
    """Full column -> wanted text value of the entry's ``where``."""
    where = entry.get("where") or {}
    return {resolve_column(results.runs, name): value_text(value) for name, value in where.items()}


def _select(table: Any, where: dict[str, str]) -> Any:
    for column, value in where.items():
        table = table[table[column].map(value_text) == value]
    return table


def _points(row: Any, label: str) -> str:
    """``label = D points [lo, hi], N seeds``: a comparison row's difference of rates in
    percentage points with its 95 % interval and its paired seeds."""
    low, mid, high = (100 * row[key] for key in ("difference_lo", "difference", "difference_hi"))
    return f"{label} = {mid:+.1f} points [{low:+.1f}, {high:+.1f}], {int(row['seeds'])} seeds"


def _compare(entry: dict[str, Any], tables: _Tables) -> Checked:
    results = tables.results(entry["folder"])
    spec = parse_compare(results, entry["compare"])
    where = _where(results, entry)
    by = [*where, spec.column]
    table = _select(tables.comparison(entry["folder"], by, spec), where)
    rows = table[table["metric"] == entry["metric"]]
    if len(rows) != 1:
        raise PhbenchError(f"claim {entry['claim']!r}: {len(rows)} comparison rows match")
    row = rows.iloc[0]
    if entry["metric"] in RATE_METRICS:  # a ratio of rates is 0 / 0 where both fail
        ours = _points(row, f"{spec.a} − {spec.b}")
    else:
        ours = (
            f"{spec.a} / {spec.b} = {row['ratio']:.3g} [{row['ratio_lo']:.3g}, "
            f"{row['ratio_hi']:.3g}], {int(row['seeds'])} seeds"
        )
    expected = entry.get("expect", "better")
    seeds = f"{side_text(spec.a, row, 'a')}; {side_text(spec.b, row, 'b')}"
    if row["verdict"] == "no difference":
        return ours, seeds, "not reproduced"
    return ours, seeds, "reproduced" if row["verdict"] == expected else "opposite"


def _group_row(entry: dict[str, Any], tables: _Tables, table_of: Callable[..., Any]) -> Any:
    """The one row of ``table_of(results, by, resamples=...)`` in the entry's ``where``."""
    where = _where(tables.results(entry["folder"]), entry)
    table = _select(tables.groups(entry["folder"], table_of, list(where)), where)
    if len(table) != 1:
        raise PhbenchError(f"claim {entry['claim']!r}: {len(table)} groups match its where")
    return table.iloc[0]


def _success(entry: dict[str, Any], tables: _Tables) -> Checked:
    row = _group_row(entry, tables, comparison_table)
    ours = (
        f"success {100 * row['success_rate']:.1f} % [{100 * row['success_rate_lo']:.1f}, "
        f"{100 * row['success_rate_hi']:.1f}], {int(row['seeds'])} seeds"
    )
    reached = row["success_rate"] >= float(entry["at_least"])
    return ours, _group_reliability(row), "reproduced" if reached else "not reproduced"


def _below(entry: dict[str, Any], tables: _Tables) -> Checked:
    row, metric = _group_row(entry, tables, metrics_table), entry["metric"]
    mean, low, high = (row[f"{metric}_{part}"] for part in ("mean", "lo", "hi"))
    ours = f"{metric} {mean:.3g} [{low:.3g}, {high:.3g}], {int(row['seeds'])} seeds"
    return ours, NO_RELIABILITY, "reproduced" if high < float(entry["level"]) else "not reproduced"


def _best(entry: dict[str, Any], tables: _Tables) -> Checked:
    results = tables.results(entry["folder"])
    where = _where(results, entry)
    column = resolve_column(results.runs, entry["column"])
    by = [*where, column]
    table = _select(tables.groups(entry["folder"], comparison_table, by), where)
    expected = value_text(entry["expect"])
    values = table[column].map(value_text)
    if expected not in set(values) or len(table) < 2:
        raise PhbenchError(f"claim {entry['claim']!r}: needs {column}={expected} and another")
    # stable: among tied rates the first value in table order, the same on every machine
    ranked = table.assign(value=values).sort_values("success_rate", ascending=False, kind="stable")
    best, rival = ranked.iloc[0], ranked[ranked["value"] != expected].iloc[0]
    spec = CompareSpec(column, expected, rival["value"])
    compared = _select(tables.comparison(entry["folder"], by, spec), where)
    row = compared[compared["metric"] == "success_rate"].iloc[0]
    name = short_name(column)
    ours = f"highest at {name}={best['value']} ({100 * best['success_rate']:.1f} %); " + _points(
        row, f"{name} {expected} − {rival['value']}"
    )
    verdicts = {"better": "reproduced", "worse": "opposite"}
    seeds = f"{side_text(expected, row, 'a')}; {side_text(rival['value'], row, 'b')}"
    return ours, seeds, verdicts.get(row["verdict"], "not reproduced")


CHECKS = {"compare": _compare, "success": _success, "below": _below, "best": _best}


def markdown_claims(path: Path, root: Path, resamples: int = RESAMPLES) -> str:
    """The claims table in Markdown (see the module); each folder is read and each table
    computed once for all the claims (``shared_loads``, ``_Tables``)."""
    lines = [
        "| claim | seed | ours [95 % CI] | seeds ≥ 95 % success | verdict |",
        "|---|---|---|---|---|",
    ]
    tables = _Tables(root, resamples)
    with shared_loads():
        for entry in read_claims(path):
            if entry["kind"] == "pending":
                reason = f"not in the archive yet: {entry.get('reason', '')}".strip()
                ours, seeds, verdict = reason, NO_RELIABILITY, "pending"
            else:
                ours, seeds, verdict = CHECKS[entry["kind"]](entry, tables)
            lines.append(f"| {entry['claim']} | {entry['seed']} | {ours} | {seeds} | {verdict} |")
    return "\n".join(lines) + "\n"
