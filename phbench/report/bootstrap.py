"""Seeded percentile bootstrap of episode statistics, over runs and then episodes.

A group holds R runs with n_1, ..., n_R episodes. One bootstrap sample is drawn as

- R = 1: n_1 episodes with replacement;
- R >= 2 (several seeds): R runs with replacement, then, for each drawn run r, n_r of its
  episodes with replacement; the drawn episodes are pooled.

A statistic (a mean) is computed on every one of ``resamples`` samples, and the 95 %
interval is the 2.5 % and 97.5 % percentiles of those values. Resampling runs first lets
the interval include the seed-to-seed spread, not only the spread of the test states.
Samples come from ``numpy.random.default_rng([seed, stream])``: the same seed, stream and
data give the same interval.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

RESAMPLES = 1000
LEVEL = 0.95


def resample_indices(
    sizes: Sequence[int], resamples: int, rng: np.random.Generator
) -> Iterator[np.ndarray]:
    """Row indices (into the runs' episodes stacked in order) of each bootstrap sample."""
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
    count = len(sizes)
    for _ in range(resamples):
        chosen = rng.integers(count, size=count) if count > 1 else np.zeros(1, dtype=int)
        yield np.concatenate([offsets[r] + rng.integers(sizes[r], size=sizes[r]) for r in chosen])


def _mean(values: np.ndarray) -> float:
    """The mean of the finite values (NaN marks an excluded episode); NaN when none."""
    kept = values[~np.isnan(values)]
    return float(kept.mean()) if kept.size else float("nan")


def mean_intervals(
    columns: dict[str, np.ndarray],
    sizes: Sequence[int],
    *,
    resamples: int = RESAMPLES,
    seed: int = 0,
    stream: int = 0,
) -> dict[str, tuple[float, float]]:
    """Column -> 95 % interval of its mean (NaN entries left out of every mean).

    ``columns`` are aligned arrays over the stacked episodes of the runs (``sizes``
    episodes each, in order), so every column is resampled with the same draws.
    """
    sizes = [size for size in sizes if size > 0]
    if not sizes:
        return {name: (float("nan"), float("nan")) for name in columns}
    rng = np.random.default_rng([seed, stream])
    draws: dict[str, list[float]] = {name: [] for name in columns}
    for rows in resample_indices(sizes, resamples, rng):
        for name, values in columns.items():
            draws[name].append(_mean(values[rows]))
    tail = 100 * (1 - LEVEL) / 2
    intervals = {}
    for name, values in draws.items():
        finite = np.asarray(values)[~np.isnan(values)]
        if finite.size == 0:
            intervals[name] = (float("nan"), float("nan"))
        else:
            low, high = np.percentile(finite, [tail, 100 - tail])
            intervals[name] = (float(low), float(high))
    return intervals
