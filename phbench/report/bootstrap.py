"""Seeded two-level bootstrap of episode statistics: over training seeds, then test episodes.

The episodes of a group of runs form a matrix X of shape (S, E): one row per run (training
seed), one column per test episode (the same seeded test states in every run, so column e
is the same initial state in every row); NaN marks an excluded value (a diverged
episode's effort, or a run with fewer episodes than E). One bootstrap sample draws

    S row indices with replacement (seeds), then E column indices with replacement (test
    states), and takes X[rows][:, columns].

With S = 1 the first stage draws the one run, so the interval is over the test episodes
only and carries no seed-to-seed spread (reports label such tables). The 95 % interval of a
statistic is the 2.5 % and 97.5 % percentiles of its ``resamples`` bootstrap values.

Paired comparison of two groups A and B on the same seeds (rows) and test states (columns):
every bootstrap sample uses the SAME row and column indices for both, so their shared
seed-to-seed and state-to-state variation cancels in

- ``difference`` = mean(A) - mean(B) and ``ratio`` = mean(A) / mean(B);
- ``p_better``, the probability of improvement P(A better than B): for a random test
  state e and a random seed of each (i of A, j of B), P(A_ie < B_je) + P(A_ie = B_je) / 2
  when lower is better (> when higher), averaged over states (the per-task Mann-Whitney
  statistic of the reliable-evaluation literature, averaged over tasks). A NaN (diverged)
  value is worse than any finite one.

The verdict at 95 %: ``better`` when the difference's interval lies entirely on A's good
side of 0, ``worse`` when entirely on the other, else ``no difference``.

Why not ``scipy.stats.bootstrap``: it resamples one level (observations, jointly for paired
samples); the two-level draw above (seeds, then the test states the paired groups share)
needs two. For S = 1 the two agree: the test checks our episode-level interval of a mean
against ``scipy.stats.bootstrap``'s percentile interval. Samples come from
``numpy.random.default_rng([seed, stream])``: the same seed, stream and data give the same
interval.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

RESAMPLES = 1000
LEVEL = 0.95


@dataclass(frozen=True)
class Draws:
    """The indices of ``resamples`` bootstrap samples of an (S, E) matrix X.

    Sample r is X[rows[r]][:, columns[r]], an (S, E) matrix of drawn entries. The derived
    indices and counts (``cached_property``) are computed once per draws and shared by
    every matrix they resample (both sides of a paired comparison).

    Attributes:
        rows: (resamples, S) row (seed) indices.
        columns: (resamples, E) column (test state) indices.
    """

    rows: np.ndarray
    columns: np.ndarray

    @functools.cached_property
    def _flat(self) -> np.ndarray:
        """(resamples, S, E) indices into X.ravel() of every sample's entries."""
        states = self.columns.shape[1]
        return (self.rows * states)[:, :, None] + self.columns[:, None, :]

    def means(self, matrix: np.ndarray) -> np.ndarray:
        """The mean of the entries that are not NaN of every sample of ``matrix`` (S, E),
        shape (resamples,); NaN where a sample has none. The sum of sample r adds its drawn
        entries (0 for NaN) in the order of X[rows[r]][:, columns[r]]; their count is
        sum_{i, e} n[r, i] F[i, e] m[r, e] with F = (X is not NaN), n = ``row_counts`` and
        m = ``column_counts`` (exact integers)."""
        finite = ~np.isnan(matrix)
        total = np.take(np.where(finite, matrix, 0.0), self._flat).sum(axis=(1, 2))
        count = ((self.row_counts @ finite.astype(float)) * self.column_counts).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, total / np.maximum(count, 1), np.nan)

    @functools.cached_property
    def row_counts(self) -> np.ndarray:
        """n (resamples, S): n[r, i] = how often sample r drew row i."""
        return _counts(self.rows)

    @functools.cached_property
    def column_counts(self) -> np.ndarray:
        """m (resamples, E): m[r, e] = how often sample r drew column e."""
        return _counts(self.columns)


def _counts(indices: np.ndarray) -> np.ndarray:
    """c (R, K) with c[r, k] = the number of entries k in row r of ``indices`` (R, K)."""
    count, width = indices.shape
    offsets = width * np.arange(count)[:, None]
    return np.bincount((indices + offsets).ravel(), minlength=count * width).reshape(count, width)


@functools.lru_cache(maxsize=1)
def draws(shape: tuple[int, int], resamples: int, seed: int, stream: int) -> Draws:
    """Seeds, then test states, drawn with replacement (see the module). A function of its
    arguments only: the last draws are kept (``lru_cache``, one entry) and shared,
    read-only, by the metrics of one group, which a table resamples one after the other
    with the same arguments."""
    rng = np.random.default_rng([seed, stream])
    count, states = shape
    rows = rng.integers(count, size=(resamples, count))
    columns = rng.integers(states, size=(resamples, states))
    rows.setflags(write=False)
    columns.setflags(write=False)
    return Draws(rows, columns)


def episode_matrix(parts: list[np.ndarray]) -> np.ndarray:
    """The (S, E) matrix of the runs' episode values (``parts``, one array per run in
    episode order), padded with NaN to the longest run."""
    width = max((len(part) for part in parts), default=0)
    matrix = np.full((len(parts), width), np.nan)
    for row, part in enumerate(parts):
        matrix[row, : len(part)] = part
    return matrix


def _nanmean(values: np.ndarray, axis: tuple[int, ...]) -> np.ndarray:
    """Mean over ``axis`` of the finite entries; NaN where none is finite."""
    finite = ~np.isnan(values)
    count = finite.sum(axis=axis)
    total = np.where(finite, values, 0.0).sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def percentile_interval(values: np.ndarray) -> tuple[float, float]:
    """The 95 % percentile interval of bootstrap values (NaN ones left out)."""
    finite = values[~np.isnan(values)]
    if finite.size == 0:
        return float("nan"), float("nan")
    tail = 100 * (1 - LEVEL) / 2
    low, high = np.percentile(finite, [tail, 100 - tail])
    return float(low), float(high)


def mean_interval(
    matrix: np.ndarray, *, resamples: int = RESAMPLES, seed: int = 0, stream: int = 0
) -> tuple[float, float]:
    """The 95 % interval of the mean of the finite entries of ``matrix`` (S, E)."""
    if matrix.size == 0:
        return float("nan"), float("nan")
    sample = draws(matrix.shape, resamples, seed, stream)
    return percentile_interval(sample.means(matrix))


def interquartile_mean(values: np.ndarray) -> float:
    """The mean of the middle 50 % of the finite values (IQM: 25 % trimmed at each end)."""
    from scipy.stats import trim_mean

    kept = values[~np.isnan(values)]
    return float(trim_mean(kept, 0.25)) if kept.size else float("nan")


@dataclass(frozen=True)
class Paired:
    """A paired comparison of groups A and B on one metric (see the module).

    Attributes:
        mean_a, mean_b: the means of the finite entries.
        difference, difference_lo, difference_hi: mean(A) - mean(B) and its 95 % interval.
        ratio, ratio_lo, ratio_hi: mean(A) / mean(B) and its 95 % interval.
        p_better, p_better_lo, p_better_hi: P(A better than B) and its 95 % interval.
        verdict: ``better``, ``worse`` or ``no difference`` (A against B, at 95 %).
    """

    mean_a: float
    mean_b: float
    difference: float
    difference_lo: float
    difference_hi: float
    ratio: float
    ratio_lo: float
    ratio_hi: float
    p_better: float
    p_better_lo: float
    p_better_hi: float
    verdict: str


def wins(a: np.ndarray, b: np.ndarray, lower_is_better: bool) -> np.ndarray:
    """W[e, i, j] = 1 when A's seed i beats B's seed j on state e, 1/2 on a tie, else 0
    (NaN, a diverged value, loses to any finite value and ties with NaN)."""
    worst = np.inf if lower_is_better else -np.inf
    a = np.where(np.isnan(a), worst, a).T[:, :, None]
    b = np.where(np.isnan(b), worst, b).T[:, None, :]
    better = a < b if lower_is_better else a > b
    return better + 0.5 * (a == b)


def resampled_wins(won: np.ndarray, sample: Draws) -> np.ndarray:
    """The probability of improvement of every bootstrap sample, shape (resamples,).

    With W = ``won`` (E, S, S, from ``wins``), sample r draws states c_1..c_E and seeds
    s_1..s_S; its value is the mean of W[c_e, s_i, s_j] over all (e, i, j). With the draw
    counts n = ``row_counts`` (R, S) and m = ``column_counts`` (R, E) that mean is

        sum_{c, k, l} m[r, c] n[r, k] W[c, k, l] n[r, l] / (E S S),

    computed exactly: W's entries are 0, 1/2 or 1 and the counts integers, so every partial
    sum is a multiple of 1/2 of at most E S S, held exactly in float64 in any order of
    summation, and the quotient equals the mean of the drawn entries bit for bit.
    """
    states, seeds, _ = won.shape
    n, m = sample.row_counts, sample.column_counts
    per_seeds = (m @ won.reshape(states, seeds * seeds)).reshape(-1, seeds, seeds)
    return np.einsum("ri,rij,rj->r", n, per_seeds, n) / (states * seeds * seeds)


def _ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(b != 0, a / np.where(b != 0, b, 1.0), np.nan)


def paired_comparison(
    a: np.ndarray,
    b: np.ndarray,
    lower_is_better: bool,
    *,
    resamples: int = RESAMPLES,
    seed: int = 0,
    stream: int = 0,
) -> Paired:
    """Compare A (S, E) with B (S, E), row i of both the same seed (see the module)."""
    if a.shape != b.shape or a.size == 0:
        raise ValueError(f"paired matrices must share a non-empty shape, got {a.shape}, {b.shape}")
    sample = draws(a.shape, resamples, seed, stream)
    mean_a, mean_b = (_nanmean(m, axis=(0, 1)) for m in (a, b))
    boot_a, boot_b = sample.means(a), sample.means(b)
    won = wins(a, b, lower_is_better)
    difference = boot_a - boot_b
    low, high = percentile_interval(difference)
    good_low, good_high = (low, high) if not lower_is_better else (-high, -low)
    verdict = "better" if good_low > 0 else "worse" if good_high < 0 else "no difference"
    ratio_lo, ratio_hi = percentile_interval(_ratio(boot_a, boot_b))
    p_lo, p_hi = percentile_interval(resampled_wins(won, sample))
    return Paired(
        mean_a=float(mean_a),
        mean_b=float(mean_b),
        difference=float(mean_a - mean_b),
        difference_lo=low,
        difference_hi=high,
        ratio=float(_ratio(np.asarray(mean_a), np.asarray(mean_b))),
        ratio_lo=ratio_lo,
        ratio_hi=ratio_hi,
        p_better=float(won.mean()),
        p_better_lo=p_lo,
        p_better_hi=p_hi,
        verdict=verdict,
    )
