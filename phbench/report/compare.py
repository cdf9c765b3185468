"""Paired comparison of two groups of runs: ``phbench report FOLDER --compare COLUMN=A,B``.

Runs are split by the value of one spec column (``controller=oes,pd_plus``: A = the oes
runs, B = the pd_plus runs) within each group of the other ``--by`` columns, less those
that go with the compared column (one value on each side, such as ``iters`` zipped with
the controller: ``companions``). Within a
group, A's and B's runs are paired by training seed (seeds that only one side has are left
out and counted), and their episodes by test state: every run is scored on the same
seeded test states (``phbench.seeds.TEST_SEED``), which the comparison checks.
Per metric (``phbench.report.tables.METRICS``), ``phbench.report.bootstrap.paired_comparison``
gives the difference and ratio of the means with 95 % intervals, the probability of
improvement P(A better than B) and the verdict.

Columns of the comparison table (``compare.csv``): the other ``--by`` columns, ``metric``,
``seeds`` (paired seeds), ``unpaired_seeds``, ``episodes`` (test states per seed),
``mean_a``, ``mean_b``, ``difference`` (A - B) with ``_lo``/``_hi``, ``ratio`` (A / B)
with ``_lo``/``_hi``, ``p_better`` with ``_lo``/``_hi``, ``verdict``, and each side's seed
reliability over all its runs in the group, failed ones included (``reached_a``, ``runs_a``,
``below_a``: the seeds whose runs did not reach the success level; the same for B;
``phbench.report.reliability``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from phbench.errors import PhbenchError
from phbench.report.bootstrap import RESAMPLES, paired_comparison
from phbench.report.data import SEED, Results, groups, resolve_column, short_name, value_text
from phbench.report.reliability import SUCCESS_LEVEL, Reliability, count_text, reliability
from phbench.report.tables import METRICS, evaluated, metric_matrix, run_episodes, run_seeds


@dataclass(frozen=True)
class CompareSpec:
    """Compare the runs whose ``column`` reads ``a`` with those that read ``b``."""

    column: str
    a: str
    b: str


def parse_compare(results: Results, text: str) -> CompareSpec:
    """``COLUMN=A,B`` (a short or full spec column, two of its values) as a spec."""
    name, equals, values = text.partition("=")
    parts = [part.strip() for part in values.split(",") if part.strip()]
    if not equals or len(parts) != 2 or parts[0] == parts[1]:
        raise PhbenchError(f"--compare {text!r}: expected COLUMN=A,B with two different values")
    column = resolve_column(results.runs, name.strip())
    present = {value_text(value) for value in results.runs[column].dropna()}
    for part in parts:
        if part not in present:
            known = ", ".join(sorted(present))
            raise PhbenchError(f"--compare {text!r}: no run has {name}={part} (known: {known})")
    return CompareSpec(column, parts[0], parts[1])


def _runs_by_seed(results: Results, run_ids: list[str]) -> dict[int, str]:
    """seed -> run id; an error when one side of a comparison has two runs of one seed."""
    runs = results.runs.set_index("run_id").loc[run_ids]
    seeds = runs[SEED].astype(int) if SEED in runs else pd.Series(range(len(runs)), runs.index)
    if seeds.duplicated().any():
        raise PhbenchError(
            "--compare: a side has several runs of one seed in a group; add the column that "
            "tells them apart to --by"
        )
    return {int(seed): str(run_id) for run_id, seed in seeds.items()}


#: tolerances of "the same test state" (rad, rad/s): float32 rounding of the stored velocities
STATE_RTOL, STATE_ATOL = 1e-4, 1e-5


def _check_same_states(frames: list[pd.DataFrame]) -> None:
    """An error unless every run (its episodes, ``frames``) was scored on the same test
    initial states. The stored velocities qdot0 = M(q)^-1 p are computed in the run's float
    dtype, so two runs of one state agree to its rounding only (float32: a few 1e-6 between
    two ways of summing one product); a different state differs by far more than
    ``STATE_RTOL``."""
    first = None
    for frame in frames:
        columns = [c for c in frame.columns if c.startswith(("q0_", "qdot0_"))]
        values = frame[columns].to_numpy(dtype=float)
        if first is None:
            first = values
        elif values.shape != first.shape or not np.allclose(
            values, first, rtol=STATE_RTOL, atol=STATE_ATOL
        ):
            raise PhbenchError(
                f"--compare: run {frame['run_id'].iloc[0]} was scored on other test states "
                "than the rest; a paired comparison needs the same test states (same test "
                "count and task)"
            )


def companions(results: Results, by: list[str], spec: CompareSpec) -> list[str]:
    """The ``by`` columns that go with the compared column: one value among A's runs,
    another among B's (``iters`` zipped with ``controller``). They describe the two sides,
    not a group, so the comparison does not group by them."""
    runs = results.runs
    sides = [runs[runs[spec.column].map(value_text) == value] for value in (spec.a, spec.b)]
    found = []
    for column in by:
        if column == spec.column:
            continue
        values = [set(side[column].map(value_text)) for side in sides]
        if all(len(v) == 1 for v in values) and values[0] != values[1]:
            found.append(column)
    return found


def grouped_by(results: Results, by: list[str], spec: CompareSpec) -> list[str]:
    """The columns a comparison groups by: ``by`` without the compared column and its
    companions."""
    skip = {spec.column, *companions(results, by, spec)}
    return [column for column in by if column not in skip]


def comparison(
    results: Results,
    by: list[str],
    spec: CompareSpec,
    *,
    resamples: int = RESAMPLES,
    seed: int = 0,
) -> pd.DataFrame:
    """One row per group of the other ``by`` columns and metric (see the module)."""
    if not evaluated(results):
        raise PhbenchError(
            f"{results.folder}: --compare needs runs that evaluate a controller on test "
            "episodes (policy and colearn kinds)"
        )
    rest = grouped_by(results, by, spec)
    runs = results.runs.set_index("run_id")
    rows = []
    for stream, group in enumerate(groups(results, rest)):
        every = {
            key: tuple(r for r in group.run_ids if value_text(runs.loc[r, spec.column]) == value)
            for key, value in (("a", spec.a), ("b", spec.b))
        }
        side = {
            key: [r for r in ids if runs.loc[r, "status"] != "failed"] for key, ids in every.items()
        }
        if not side["a"] or not side["b"]:
            continue
        a_seeds, b_seeds = _runs_by_seed(results, side["a"]), _runs_by_seed(results, side["b"])
        paired = sorted(set(a_seeds) & set(b_seeds))
        if not paired:
            continue
        a_runs = run_episodes(results, tuple(a_seeds[s] for s in paired))
        b_runs = run_episodes(results, tuple(b_seeds[s] for s in paired))
        _check_same_states([*a_runs, *b_runs])
        unpaired = len(set(a_seeds) ^ set(b_seeds))
        key = dict(zip(rest, group.values, strict=True))
        reliable = {name: _side_reliability(results, ids) for name, ids in every.items()}
        for metric in METRICS:
            a, b = metric_matrix(a_runs, metric), metric_matrix(b_runs, metric)
            result = paired_comparison(
                a, b, metric.lower_is_better, resamples=resamples, seed=seed, stream=stream
            )
            rows.append(
                key
                | {
                    "metric": metric.name,
                    "seeds": len(paired),
                    "unpaired_seeds": unpaired,
                    "episodes": a.shape[1],
                }
                | asdict(result)
                | _reliability_columns(reliable)
            )
    if not rows:
        raise PhbenchError(
            f"--compare: no group has runs of both {short_name(spec.column)}={spec.a} and "
            f"{spec.b} on a common seed"
        )
    return pd.DataFrame(rows)


def _side_reliability(results: Results, run_ids: tuple[str, ...]) -> Reliability:
    """The seed reliability of one side's runs in a group (failed runs included)."""
    return reliability(run_episodes(results, run_ids), run_seeds(results, run_ids))


def _reliability_columns(reliable: dict[str, Reliability]) -> dict[str, object]:
    """``reached_a``, ``runs_a``, ``below_a`` (seeds, space-separated) and the same for B."""
    columns: dict[str, object] = {}
    for name, side in reliable.items():
        columns |= {
            f"reached_{name}": side.reached,
            f"runs_{name}": side.runs,
            f"below_{name}": " ".join(str(seed) for seed in side.below),
        }
    return columns


def side_text(name: str, row: pd.Series, side: str) -> str:
    """``oes 2/3 (seed 2 below)``: one side's runs that reached the success level."""
    return f"{name} " + count_text(
        int(row[f"reached_{side}"]), int(row[f"runs_{side}"]), row[f"below_{side}"]
    )


def _number(value: float, rate: bool) -> str:
    if np.isnan(value):
        return "–"
    return f"{100 * value:.1f} %" if rate else f"{value:.4g}"


def _interval(value: float, low: float, high: float, rate: bool) -> str:
    return f"{_number(value, rate)} [{_number(low, rate)}, {_number(high, rate)}]"


def comparison_cells(
    table: pd.DataFrame, by: list[str], spec: CompareSpec
) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the comparison table's text cells, one row per group and metric."""
    rest = [column for column in by if column in table.columns]
    a, b = spec.a, spec.b
    header = [short_name(c) for c in rest] + [
        "metric",
        "seeds",
        a,
        b,
        f"{a} − {b} [95 % CI]",
        f"{a} / {b} [95 % CI]",
        f"P({a} better) [95 % CI]",
        "verdict",
        f"seeds ≥ {100 * SUCCESS_LEVEL:.0f} % success",
    ]
    names = {metric.name: metric for metric in METRICS}
    rows = []
    for _, row in table.iterrows():
        metric = names[row["metric"]]
        rate = metric.rate
        verdict = {"better": f"{a} better", "worse": f"{a} worse"}.get(
            row["verdict"], "no difference at 95 %"
        )
        rows.append(
            [value_text(row[c]) for c in rest]
            + [
                metric.markdown,
                str(int(row["seeds"])),
                _number(row["mean_a"], rate),
                _number(row["mean_b"], rate),
                _interval(row["difference"], row["difference_lo"], row["difference_hi"], rate),
                _interval(row["ratio"], row["ratio_lo"], row["ratio_hi"], False),
                _interval(row["p_better"], row["p_better_lo"], row["p_better_hi"], False),
                verdict,
                f"{side_text(a, row, 'a')}; {side_text(b, row, 'b')}" if rate else "",
            ]
        )
    return header, rows


def comparison_note(table: pd.DataFrame, spec: CompareSpec) -> str:
    """The caption of the comparison table: seeds, pairing, intervals."""
    a, b = spec.a, spec.b
    episodes = " or ".join(str(int(e)) for e in sorted(set(table["episodes"])))
    note = (
        f"Paired by training seed and test state ({episodes} test states per seed); 95 % "
        "intervals by bootstrap over the seeds, then the test states, the same draws for "
        f"both sides. P({a} better): the chance that {a} beats {b} on a random test state "
        "for a random seed of each (lower effort and error, higher success). Seeds ≥ "
        f"{100 * SUCCESS_LEVEL:.0f} % success: each side's runs whose own test states "
        "succeed that often, of all its runs in the group (failed runs included)."
    )
    if int(table["unpaired_seeds"].max()) > 0:
        note += " Seeds that only one side has were left out."
    if int(table["seeds"].min()) == 1:
        note += (
            " A row of 1 paired seed is a smoke test: its intervals are over the test states "
            "only, and its verdict says nothing about seed-to-seed spread."
        )
    return note


def markdown_comparison(table: pd.DataFrame, by: list[str], spec: CompareSpec) -> str:
    """The comparison table in Markdown and its caption (``comparison_note``)."""
    header, rows = comparison_cells(table, by, spec)
    align = ["---"] * (len(header) - 8) + ["---:"] * 6 + ["---", "---"]  # groups, metric
    text = "\n".join("| " + " | ".join(cells) + " |" for cells in [header, align, *rows])
    return text + "\n\n" + comparison_note(table, spec) + "\n"
