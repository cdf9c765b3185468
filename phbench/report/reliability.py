"""Seed reliability: how many training seeds give a policy that does the task.

A run (one training seed) *reaches the success level* when at least ``SUCCESS_LEVEL`` = 95 %
of its test episodes on the true plant succeed (|q_T - q*| < 0.05 rad,
``phbench.policy.evaluation``); a failed run, which has no episodes, does not. For a group
of n runs of which k reach it, the reliability is k / n with the exact (Clopper-Pearson)
95 % binomial interval

    [B(0.025; k, n - k + 1), B(0.975; k + 1, n - k)]

(B(p; a, b) the p-quantile of the Beta(a, b) distribution; 0 for k = 0, 1 for k = n), so
that 3 of 3 seeds reads [29.2 %, 100 %]: a claim of reliability needs many seeds. The
aggregates of a report (means, IQMs, bootstrap intervals) say how well the policies do;
this says how often training gives one that works, which a mean over seeds mixes in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from phbench.report.bootstrap import LEVEL

#: the fraction of a run's test episodes that must succeed for the run to count as reliable
SUCCESS_LEVEL = 0.95


@dataclass(frozen=True)
class Reliability:
    """k of n runs reached the success level.

    Attributes:
        reached: k, the runs whose test-episode success rate is >= ``SUCCESS_LEVEL``.
        runs: n, the runs counted (a failed run counts and never reaches it).
        low, high: the exact 95 % binomial interval of k / n (NaN for n = 0).
        below: the seeds of the runs that did not reach it, ascending.
    """

    reached: int
    runs: int
    low: float
    high: float
    below: tuple[int, ...]

    @property
    def rate(self) -> float:
        """k / n (NaN for n = 0)."""
        return self.reached / self.runs if self.runs else float("nan")


def binomial_interval(reached: int, runs: int, level: float = LEVEL) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of a binomial proportion ``reached / runs``."""
    from scipy.stats import beta

    if runs == 0:
        return float("nan"), float("nan")
    tail = (1 - level) / 2
    low = 0.0 if reached == 0 else float(beta.ppf(tail, reached, runs - reached + 1))
    high = 1.0 if reached == runs else float(beta.ppf(1 - tail, reached + 1, runs - reached))
    return low, high


def run_success_rate(episodes: pd.DataFrame) -> float:
    """The fraction of one run's test episodes (its ``episodes`` rows) that succeed; 0 for a
    run without episodes (failed)."""
    if not len(episodes):
        return 0.0
    return float(np.mean(episodes["success"].to_numpy(dtype=float)))


def reaches_level(episodes: pd.DataFrame) -> bool:
    """Whether one run's test episodes succeed often enough (``SUCCESS_LEVEL``); a failed
    run's do not."""
    return bool(len(episodes)) and run_success_rate(episodes) >= SUCCESS_LEVEL


def reliability(frames: list[pd.DataFrame], seeds: list[int]) -> Reliability:
    """The reliability of the runs whose episodes are ``frames`` (one per run, empty for a
    failed run) and whose training seeds are ``seeds`` (same order)."""
    reached = [reaches_level(frame) for frame in frames]
    low, high = binomial_interval(sum(reached), len(frames))
    below = tuple(sorted(seed for seed, ok in zip(seeds, reached, strict=True) if not ok))
    return Reliability(sum(reached), len(frames), low, high, below)


def count_text(reached: int, runs: int, below: str) -> str:
    """``2/3 (seed 2 below)``: k of n runs at the success level and the seeds of the others
    (``below``, space-separated as the tables store them)."""
    seeds = str(below).split()
    if not seeds:
        return f"{reached}/{runs}"
    return f"{reached}/{runs} (seed{'s' if len(seeds) > 1 else ''} {', '.join(seeds)} below)"
