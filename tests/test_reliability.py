"""Seed reliability: the runs whose own test episodes succeed >= 95 % of the time, with an
exact binomial interval, in the comparison table, the paired comparison and the claims."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest
from test_statistics import CONTROLLER, synthetic

from phbench.report.compare import comparison, markdown_comparison, parse_compare
from phbench.report.reliability import (
    SUCCESS_LEVEL,
    binomial_interval,
    count_text,
    reaches_level,
    reliability,
)
from phbench.report.tables import comparison_table, markdown_table


@pytest.mark.parametrize(("reached", "runs"), [(0, 3), (1, 3), (3, 3), (9, 10), (0, 1), (5, 5)])
def test_the_interval_is_the_exact_clopper_pearson_one(reached: int, runs: int) -> None:
    expected = binomtest(reached, runs).proportion_ci(0.95, method="exact")
    assert binomial_interval(reached, runs) == pytest.approx((expected.low, expected.high))


def test_three_of_three_seeds_is_a_wide_interval() -> None:
    low, high = binomial_interval(3, 3)
    assert high == 1.0 and low == pytest.approx(0.2924, abs=1e-4)  # (0.025)^(1/3)


def test_a_run_reaches_the_level_at_95_percent_of_its_states() -> None:
    def frame(successes: int) -> pd.DataFrame:
        return pd.DataFrame({"success": [True] * successes + [False] * (20 - successes)})

    assert reaches_level(frame(19)) and not reaches_level(frame(18))  # 95 % vs 90 %
    assert not reaches_level(frame(0).iloc[:0])  # a failed run has no episodes
    counted = reliability([frame(20), frame(10), frame(0).iloc[:0]], [0, 1, 2])
    assert (counted.reached, counted.runs, counted.below) == (1, 3, (1, 2))
    assert counted.rate == pytest.approx(1 / 3)
    assert count_text(counted.reached, counted.runs, "1 2") == "1/3 (seeds 1, 2 below)"
    assert count_text(3, 3, "") == "3/3"


def test_the_table_and_the_comparison_count_the_seeds_at_the_level() -> None:
    """oes succeeds on every state of every seed; pd_plus's seeds 1 and 3 on ~half."""
    results = synthetic(
        {"oes": [10, 12, 11, 13], "pd_plus": [14, 15, 13, 16]},
        {"oes": [1.0] * 4, "pd_plus": [1.0, 0.5, 1.0, 0.5]},
    )
    table = comparison_table(results, [CONTROLLER], resamples=50).set_index(CONTROLLER)
    assert table.loc["oes", ["reliable_runs", "runs", "seeds_below"]].tolist() == [4, 4, ""]
    assert table.loc["pd_plus", ["reliable_runs", "seeds_below"]].tolist() == [2, "1 3"]
    low, high = binomial_interval(2, 4)
    assert table.loc["pd_plus", ["reliability_lo", "reliability_hi"]].tolist() == [low, high]
    text = markdown_table(table.reset_index(), [CONTROLLER])
    assert f"seeds ≥ {100 * SUCCESS_LEVEL:.0f} % success [95 % CI]" in text
    assert f"| 2/4 [{100 * low:.1f}, {100 * high:.1f}] % |" in text
    spec = parse_compare(results, "controller=oes,pd_plus")
    compared = comparison(results, [CONTROLLER], spec, resamples=50)
    assert set(compared["reached_a"]) == {4} and set(compared["below_b"]) == {"1 3"}
    printed = markdown_comparison(compared, [CONTROLLER], spec)
    assert "oes 4/4; pd_plus 2/4 (seeds 1, 3 below)" in printed


def test_the_performance_profile_is_the_fraction_of_runs_at_each_score() -> None:
    """At s = 95 % the success profile is the seed reliability; a run counts at every
    effort above its own mean effort."""
    import matplotlib.pyplot as plt

    from phbench.report.context import Context
    from phbench.report.data import groups
    from phbench.report.result_figures import profiles

    results = synthetic(
        {"oes": [10, 12, 11, 13], "pd_plus": [14, 15, 13, 16]},
        {"oes": [1.0] * 4, "pd_plus": [1.0, 0.5, 1.0, 0.5]},
    )
    [drawn] = profiles(Context(results, [CONTROLLER], groups(results, [CONTROLLER])))
    success, effort = drawn.figure.axes[:2]
    lines = {line.get_label().split(" (")[0]: line for line in success.lines[:2]}
    for name, reliable in (("oes", 1.0), ("pd_plus", 0.5)):
        levels, fractions = lines[name].get_data()
        assert fractions[np.searchsorted(levels, SUCCESS_LEVEL)] == reliable
        assert fractions[0] == 1.0  # every run has a success rate >= 0
    _, fractions = effort.lines[0].get_data()
    assert fractions[0] == 0.0 and fractions[-1] == 1.0  # no run below the least, all at most
    assert set(np.diff(fractions)) <= {0.0, 0.25, 0.5, 0.75}  # 4 runs: steps of 1/4
    plt.close(drawn.figure)
