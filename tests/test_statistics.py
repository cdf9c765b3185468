"""Seed-level statistics of reports: the two-level bootstrap, paired comparisons, training
length, best marks that respect success, and docs blocks generated from a store."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.stats import bootstrap

from phbench.cli.main import main
from phbench.errors import PhbenchError
from phbench.report.bootstrap import (
    draws,
    interquartile_mean,
    mean_interval,
    paired_comparison,
    resampled_wins,
    wins,
)
from phbench.report.claims import markdown_claims
from phbench.report.compare import comparison, markdown_comparison, parse_compare
from phbench.report.data import Results, load_results, shared_loads
from phbench.report.generated import regenerate, regenerate_files
from phbench.report.tables import caption, comparison_table, markdown_table
from phbench.report.training import stable_from, training_table
from phbench.seeds import PURPOSES, stream
from phbench.sweep.spec import RunOutcome
from phbench.sweep.store import Store

CONTROLLER = "experiment.options.controller"
STATES = 40


def synthetic(effort: dict[str, list[float]], success: dict[str, list[float]]) -> Results:
    """A store of controllers x seeds: run (c, s) has effort ``effort[c][s]`` + the state's
    offset on every test state, success with probability ``success[c][s]`` (seeded)."""
    rng = np.random.default_rng(0)
    offsets = rng.normal(0.0, 1.0, STATES)
    runs, episodes, curves = [], [], []
    for name, levels in effort.items():
        for seed, level in enumerate(levels):
            run_id = f"{name}-{seed}"
            runs.append({"run_id": run_id, CONTROLLER: name, "seed": seed, "status": "ok"})
            episodes.append(
                pd.DataFrame(
                    {
                        "run_id": run_id,
                        "episode": np.arange(STATES),
                        "q0_1": np.linspace(-1, 1, STATES),
                        "qdot0_1": 0.0,
                        "effort_u2": level + offsets,
                        "terminal_error": 0.01 * (1 + seed),
                        "success": rng.random(STATES) < success[name][seed],
                        "diverged": False,
                    }
                )
            )
            for step in range(0, 101, 10):
                curves.append(
                    {
                        "run_id": run_id,
                        "iteration": 0,
                        "phase": "phi",
                        "step": step,
                        "effort_u2": level * (1 + 2.0 * np.exp(-step / 15)),
                        "terminal_error": 0.01,
                        "success_rate": 1.0,
                    }
                )
    tables = {
        "runs": pd.DataFrame(runs),
        "episodes": pd.concat(episodes, ignore_index=True),
        "convergence": pd.DataFrame(curves),
    }
    return Results(Path("synthetic"), tables, [CONTROLLER])


def test_seed_streams_are_distinct_and_fixed() -> None:
    draws = {
        stream(seed, purpose, k) for seed in range(4) for purpose in PURPOSES for k in range(5)
    }
    assert len(draws) == 4 * len(PURPOSES) * 5  # no two seeds, purposes or steps share one
    assert stream(0, "policy_batch", 1) != stream(1, "policy_batch", 0)  # not seed + k
    assert stream(3, "model_init") == stream(3, "model_init") < 2**63
    with pytest.raises(PhbenchError, match="unknown random stream"):
        stream(0, "nonsense")


def test_one_seed_interval_matches_scipy() -> None:
    values = np.random.default_rng(1).exponential(2.0, 300)
    ours = mean_interval(values[None, :], resamples=4000, seed=2)
    theirs = bootstrap((values,), np.mean, n_resamples=4000, method="percentile", random_state=2)
    interval = theirs.confidence_interval
    width = interval.high - interval.low
    assert abs(ours[0] - interval.low) < 0.05 * width
    assert abs(ours[1] - interval.high) < 0.05 * width


def test_interquartile_mean_trims_a_quarter_each_side() -> None:
    assert interquartile_mean(np.array([0.0, 1, 2, 3, 4, 5, 6, 1000])) == pytest.approx(3.5)
    assert interquartile_mean(np.array([1.0, np.nan, 3.0, 2.0])) == pytest.approx(2.0)


def test_paired_comparison_cancels_shared_variation() -> None:
    rng = np.random.default_rng(0)
    shared = rng.normal(0, 10, (5, 50)) + rng.normal(0, 10, (5, 1))  # state and seed effects
    a, b = 100 + shared, 101 + shared  # A is better by exactly 1 everywhere
    result = paired_comparison(a, b, lower_is_better=True, resamples=500)
    assert result.difference == pytest.approx(-1.0)
    assert result.difference_lo == pytest.approx(-1.0) and result.difference_hi == pytest.approx(
        -1.0
    )
    assert result.verdict == "better"
    assert 0.5 < result.p_better < 1.0
    same = paired_comparison(a, a, lower_is_better=True, resamples=200)
    assert (same.verdict, same.p_better, same.ratio) == ("no difference", 0.5, 1.0)
    worse = paired_comparison(b, a, lower_is_better=True, resamples=200)
    assert worse.verdict == "worse"
    higher = paired_comparison(b, a, lower_is_better=False, resamples=200)
    assert higher.verdict == "better"


def test_diverged_values_lose_every_comparison() -> None:
    a = np.array([[np.nan, np.nan]])
    b = np.array([[5.0, 7.0]])
    assert paired_comparison(a, b, lower_is_better=True, resamples=50).p_better == 0.0


def with_nan(values: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``values`` with a fifth of its entries, and all of its last row, NaN."""
    values[rng.random(values.shape) < 0.2] = np.nan
    values[-1] = np.nan
    return values


@pytest.mark.parametrize("shape", [(5, 40), (1, 7), (3, 1), (2, 2)])
def test_the_bootstrap_by_draw_counts_equals_the_drawn_entries_bit_for_bit(
    shape: tuple[int, int],
) -> None:
    """``Draws.means`` and ``resampled_wins`` against the direct formulas: gather every
    sample's entries (X[rows][:, columns], W[columns, rows, rows]) and average, on data
    with NaN (diverged) values, a row of NaN only and, for W, many ties."""
    rng = np.random.default_rng(7)
    sample = draws(shape, 300, seed=3, stream=1)
    rows, columns = sample.rows, sample.columns
    matrix = with_nan(rng.normal(0.0, 10.0, shape), rng)
    drawn = matrix[rows[:, :, None], columns[:, None, :]]
    count = (~np.isnan(drawn)).sum(axis=(1, 2))
    total = np.where(np.isnan(drawn), 0.0, drawn).sum(axis=(1, 2))
    with np.errstate(invalid="ignore"):
        direct = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    np.testing.assert_array_equal(sample.means(matrix), direct)
    a, b = (with_nan(rng.integers(0, 4, shape).astype(float), rng) for _ in range(2))
    for lower_is_better in (True, False):
        won = wins(a, b, lower_is_better)
        drawn = won[columns[:, :, None, None], rows[:, None, :, None], rows[:, None, None, :]]
        np.testing.assert_array_equal(resampled_wins(won, sample), drawn.mean(axis=(1, 2, 3)))


def test_compare_pairs_by_seed_and_gives_a_verdict(capsys: pytest.CaptureFixture) -> None:
    results = synthetic(
        {"oes": [10, 12, 11, 13, 10], "pd_plus": [14, 15, 13, 16, 15]},
        {"oes": [1.0] * 5, "pd_plus": [1.0] * 5},
    )
    spec = parse_compare(results, "controller=oes,pd_plus")
    table = comparison(results, [CONTROLLER], spec, resamples=300).set_index("metric")
    effort = table.loc["effort_u2"]
    assert effort["seeds"] == 5 and effort["episodes"] == STATES
    assert effort["difference"] == pytest.approx(11.2 - 14.6)
    assert effort["ratio"] == pytest.approx(effort["mean_a"] / effort["mean_b"])
    assert effort["difference_hi"] < 0 and effort["verdict"] == "better"
    assert table.loc["success_rate", "verdict"] == "no difference"
    text = markdown_comparison(table.reset_index(), [CONTROLLER], spec)
    assert "oes better" in text and "P(oes better)" in text and "| 5 |" in text
    assert "smoke test" not in text
    one = synthetic({"oes": [10], "pd_plus": [14]}, {"oes": [1.0], "pd_plus": [1.0]})
    one_spec = parse_compare(one, "controller=oes,pd_plus")
    single = comparison(one, [CONTROLLER], one_spec, resamples=50)
    text = markdown_comparison(single, [CONTROLLER], one_spec)
    assert "A row of 1 paired seed is a smoke test" in text
    # a column zipped with the compared one (iters: 500 for oes, 60 for pd_plus) describes
    # the sides, not a group
    iters = "experiment.options.iters"
    results.tables["runs"][iters] = results.runs[CONTROLLER].map({"oes": 500, "pd_plus": 60})
    zipped = comparison(results, [iters, CONTROLLER], spec, resamples=50)
    assert len(zipped) == 3 and iters not in zipped.columns
    for bad in ("controller=oes", "controller=oes,oes", "controller=oes,nope", "nope=a,b"):
        with pytest.raises(PhbenchError):
            parse_compare(results, bad)


def test_compare_refuses_other_test_states() -> None:
    results = synthetic({"oes": [1, 2], "pd_plus": [3, 4]}, {"oes": [1, 1], "pd_plus": [1, 1]})
    episodes = results.tables["episodes"]
    episodes.loc[episodes["run_id"] == "pd_plus-1", "q0_1"] += 0.1
    spec = parse_compare(results, "controller=oes,pd_plus")
    with pytest.raises(PhbenchError, match="other test states"):
        comparison(results, [CONTROLLER], spec, resamples=50)


def test_compare_takes_float32_rounding_of_the_velocities_for_the_same_states() -> None:
    """qdot0 = M^-1 p is stored in the run's dtype: two runs of one state agree to float32
    rounding only (another summation order of the product), and that is the same state."""
    results = synthetic({"oes": [1, 2], "pd_plus": [3, 4]}, {"oes": [1, 1], "pd_plus": [1, 1]})
    episodes = results.tables["episodes"]
    episodes["qdot0_1"] = np.tile(np.linspace(-2.0, 2.0, STATES), len(episodes) // STATES)
    rows = episodes["run_id"] == "pd_plus-1"
    episodes.loc[rows, "qdot0_1"] += 6e-6 * np.sign(episodes.loc[rows, "qdot0_1"])
    spec = parse_compare(results, "controller=oes,pd_plus")
    assert len(comparison(results, [CONTROLLER], spec, resamples=50)) == 3


def test_best_marks_respect_success() -> None:
    results = synthetic(
        {"cheap": [5, 5, 5], "good": [9, 9, 9]}, {"cheap": [0.5] * 3, "good": [1.0] * 3}
    )
    table = comparison_table(results, [CONTROLLER], resamples=100)
    text = markdown_table(table, [CONTROLLER], compact=True)
    cheap = next(line for line in text.splitlines() if line.startswith("| cheap"))
    good = next(line for line in text.splitlines() if line.startswith("| good"))
    assert "**" not in cheap  # lower effort, lower success: not the best on effort
    assert good.count("**") == 2 * 4  # effort mean, IQM, success, seeds (the errors tie)
    assert "3 training seeds per group" in caption(table)
    one = comparison_table(synthetic({"x": [1]}, {"x": [1.0]}), [CONTROLLER], resamples=50)
    assert "smoke test" in caption(one) and "no seed-to-seed spread" in caption(one)
    mixed = synthetic({"x": [1], "y": [2, 2, 2]}, {"x": [1.0], "y": [1.0] * 3})
    text = caption(comparison_table(mixed, [CONTROLLER], resamples=50))
    assert text.startswith("1 to 3 training seeds per group") and "A group of 1 seed" in text


def test_training_table_applies_the_convergence_rule() -> None:
    results = synthetic({"oes": [10, 11, 12]}, {"oes": [1.0] * 3})
    row = training_table(results, [CONTROLLER]).iloc[0]
    assert (row["seeds"], row["steps"]) == (3, 100)
    # effort = level (1 + 2 exp(-step / 15)) is within 5 % of the final from step 60 on
    assert row["stable_from"] == 60 and row["verdict"] == "converged"
    late = pd.DataFrame(
        {"step": [0, 50, 100], "effort_u2": [3.0, 2.0, 1.0], "success_rate": [1.0, 1.0, 1.0]}
    )
    assert stable_from(late) == 100


def write_store(results: Results, folder: Path) -> Path:
    """The synthetic tables as a real store, one run folder per run."""
    store = Store(folder)
    for run_id in results.runs["run_id"]:
        tables = {name: frame[frame["run_id"] == run_id] for name, frame in results.tables.items()}
        store.write(RunOutcome(run_id, "ok", "", 0.0, tables))
    return folder


def test_docs_blocks_regenerate_and_check(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    results = synthetic({"oes": [10, 12], "pd_plus": [14, 15]}, {"oes": [1, 1], "pd_plus": [1, 1]})
    write_store(results, tmp_path / "archive" / "demo")
    page = tmp_path / "page.md"
    page.write_text(
        "Intro.\n\n<!-- phbench report archive/demo --by controller --compact -->\n"
        "stale text\n<!-- /phbench -->\n\n"
        "<!-- phbench report archive/demo --compare controller=oes,pd_plus -->\n"
        "<!-- /phbench -->\n"
    )
    assert main(["docs", str(page), "--root", str(tmp_path), "--check"]) == 1
    assert "stale" in capsys.readouterr().out
    assert page.read_text().count("stale text") == 1  # --check writes nothing
    assert main(["docs", str(page), "--root", str(tmp_path)]) == 0
    text = page.read_text()
    assert "stale text" not in text and "| oes |" in text and "oes better" in text
    assert regenerate(page, tmp_path, write=False) == []
    assert main(["docs", str(page), "--root", str(tmp_path), "--check"]) == 0


def test_docs_blocks_share_one_load_of_a_folder_and_leave_it_unchanged(tmp_path: Path) -> None:
    """Within ``shared_loads`` every block of every kind reads the one ``Results`` of its
    folder; regenerating them changes none of its tables; after the block a load reads the
    store afresh."""
    results = synthetic({"oes": [10, 12], "pd_plus": [14, 15]}, {"oes": [1, 1], "pd_plus": [1, 1]})
    folder = write_store(results, tmp_path / "archive" / "demo")
    entries = [
        {"claim": "oes cheaper", "seed": "-", "kind": "compare", "folder": "archive/demo",
         "compare": "controller=oes,pd_plus", "metric": "effort_u2"},
        {"claim": "oes succeeds", "seed": "-", "kind": "success", "folder": "archive/demo",
         "where": {"controller": "oes"}, "at_least": 0.9},
        {"claim": "oes best", "seed": "-", "kind": "best", "folder": "archive/demo",
         "column": "controller", "expect": "oes"},
    ]  # fmt: skip
    (tmp_path / "claims.yaml").write_text(yaml.safe_dump(entries))
    commands = (
        "report archive/demo --by controller --compact",
        "report archive/demo --compare controller=oes,pd_plus",
        "report archive/demo --by controller --training",
        "claims claims.yaml",
        "figure archive/demo --kind distributions --by controller",
    )
    page = tmp_path / "page.md"
    page.write_text("".join(f"<!-- phbench {c} -->\n<!-- /phbench -->\n" for c in commands))
    with shared_loads():
        shared = load_results(folder)
        before = {name: frame.copy() for name, frame in shared.tables.items()}
        assert len(regenerate_files([page], tmp_path, write=True)) == len(commands)
        assert load_results(folder) is shared and shared.tables.keys() == before.keys()
        for name, frame in before.items():
            pd.testing.assert_frame_equal(shared.tables[name], frame)
    assert load_results(folder) is not shared
    assert regenerate_files([page], tmp_path, write=False) == []


def test_a_claim_on_the_success_rate_gives_the_difference_in_points(tmp_path: Path) -> None:
    """A ratio of success rates is 0 / 0 when both sides fail: the claims table shows the
    success difference in percentage points, the other metrics as a ratio."""
    results = synthetic({"oes": [10, 12], "pd_plus": [14, 15]}, {"oes": [0, 0], "pd_plus": [0, 0]})
    write_store(results, tmp_path / "archive" / "demo")
    claims = tmp_path / "claims.yaml"
    entries = [
        {"claim": f"oes {metric}", "seed": "-", "kind": "compare", "folder": "archive/demo",
         "compare": "controller=oes,pd_plus", "metric": metric, "expect": "better"}
        for metric in ("success_rate", "effort_u2")
    ]  # fmt: skip
    claims.write_text(yaml.safe_dump(entries))
    rows = markdown_claims(claims, tmp_path).splitlines()[2:]
    assert "oes − pd_plus = +0.0 points [+0.0, +0.0], 2 seeds" in rows[0]
    assert rows[0].endswith("| not reproduced |")
    assert "oes / pd_plus = 0.7" in rows[1] and rows[1].endswith("| reproduced |")


def test_a_best_claim_checks_the_top_value_against_its_strongest_rival(tmp_path: Path) -> None:
    results = synthetic(
        {"a": [10, 11], "b": [10, 11], "c": [10, 11]},
        {"a": [1.0, 1.0], "b": [0.5, 0.5], "c": [0.0, 0.0]},
    )
    write_store(results, tmp_path / "archive" / "demo")
    claims = tmp_path / "claims.yaml"
    entries = [
        {"claim": f"{value} is best", "seed": "-", "kind": "best", "folder": "archive/demo",
         "column": "controller", "expect": value}
        for value in ("a", "c")
    ]  # fmt: skip
    claims.write_text(yaml.safe_dump(entries))
    best_a, best_c = markdown_claims(claims, tmp_path).splitlines()[2:]
    assert "highest at controller=a (100.0 %)" in best_a and "controller a − b = +5" in best_a
    assert best_a.endswith("| reproduced |")
    assert "controller c − a = -100.0 points" in best_c and best_c.endswith("| opposite |")
