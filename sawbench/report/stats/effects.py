"""Effect sizes with 95 % intervals for two-group comparisons.

Each function returns an :class:`Effect`: the estimate (group a minus group b), its
interval, the method's name, and a ``reason`` whenever a number is undefined (NaN) or
unbounded (``inf``), so an undefined value is never silent.

- :func:`rate_difference`: difference of two success rates with Newcombe's hybrid score
  interval (his method 10, built from the two Wilson intervals). It comes from
  ``statsmodels`` (``confint_proportions_2indep(method="newcomb")``), a maintained
  implementation that reproduces Newcombe's published worked examples.
- :func:`mean_difference`: difference of means with Welch's interval (Welch-Satterthwaite
  degrees of freedom), from ``scipy.stats.ttest_ind(equal_var=False)``.
- :func:`hodges_lehmann`: the Hodges-Lehmann shift (median of all pairwise differences)
  with the distribution-free interval that inverts the Mann-Whitney test: exact from the
  null distribution of U for small samples without ties, normal approximation (tie
  corrected, continuity corrected) otherwise. Neither scipy nor statsmodels provides it;
  the exact null distribution is counted here with the standard recursion.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from statsmodels.stats.proportion import confint_proportions_2indep

from sawbench.report.stats.core import CONFIDENCE, welch_ttest, z_value

NEWCOMBE = "Newcombe hybrid score interval (method 10, from Wilson intervals)"
WELCH_INTERVAL = "Welch interval (Welch-Satterthwaite df)"
HODGES_LEHMANN_EXACT = "Hodges-Lehmann shift, exact interval from the Mann-Whitney distribution"
HODGES_LEHMANN_NORMAL = "Hodges-Lehmann shift, interval from the normal approximation of Mann-Whitney U"
#: Largest m * n for which the exact Mann-Whitney distribution is counted.
EXACT_MAX_PAIRS = 2500


@dataclass(frozen=True)
class Effect:
    """An effect of group a against group b: ``estimate`` in [``ci_low``, ``ci_high``]."""

    estimate: float
    ci_low: float
    ci_high: float
    method: str
    reason: str = ""


def _clean(values) -> np.ndarray:
    v = np.asarray(values, dtype=float).ravel()
    return v[~np.isnan(v)]


def rate_difference(successes_a: int, trials_a: int, successes_b: int, trials_b: int,
                    confidence: float = CONFIDENCE) -> Effect:
    """Success rate of a minus that of b, with Newcombe's hybrid score interval.

    With no trials in a group the difference is undefined (NaN) and ``reason`` says so.
    """
    if trials_a <= 0 or trials_b <= 0:
        return Effect(math.nan, math.nan, math.nan, NEWCOMBE, "a group has no trials run")
    for k, n, side in ((successes_a, trials_a, "a"), (successes_b, trials_b, "b")):
        if not 0 <= k <= n:
            raise ValueError(f"group {side}: {k} successes out of {n} trials")
    d = successes_a / trials_a - successes_b / trials_b
    lo, hi = confint_proportions_2indep(successes_a, trials_a, successes_b, trials_b, method="newcomb",
                                        compare="diff", alpha=1.0 - confidence)
    return Effect(float(d), float(lo), float(hi), NEWCOMBE)


def mean_difference(a, b, confidence: float = CONFIDENCE) -> Effect:
    """Mean of a minus mean of b, with Welch's interval.

    Undefined (NaN, with ``reason``) with fewer than two values in a group, or when both
    groups are constant: there is then no variance to scale the difference by.
    """
    x, y = _clean(a), _clean(b)
    if x.size == 0 or y.size == 0:
        return Effect(math.nan, math.nan, math.nan, WELCH_INTERVAL, "a group has no trials run")
    d = float(x.mean() - y.mean())
    if x.size < 2 or y.size < 2:
        return Effect(d, math.nan, math.nan, WELCH_INTERVAL, "fewer than 2 trials in a group: no interval")
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        return Effect(d, math.nan, math.nan, WELCH_INTERVAL,
                      "both groups are constant: no variance, so no interval")
    ci = welch_ttest(x, y).confidence_interval(confidence)
    return Effect(d, float(ci.low), float(ci.high), WELCH_INTERVAL)


@lru_cache(maxsize=256)
def _u_counts(m: int, n: int) -> np.ndarray:
    """Number of arrangements giving each U = 0..m*n under the null (m + n distinct values).

    Recursion on the largest observation: it belongs to x (then it exceeds all n values of
    y, adding n to U) or to y (adding nothing): c(m, n) = shift(c(m-1, n), n) + c(m, n-1).
    Counts are floats (exact up to 2**53, then relative error 1e-16: enough for a cdf).
    """
    if m == 0 or n == 0:
        out = np.ones(1)
    else:
        out = np.zeros(m * n + 1)
        out[n:] += _u_counts(m - 1, n)
        prev = _u_counts(m, n - 1)
        out[: prev.size] += prev
    out.setflags(write=False)
    return out


def mann_whitney_cdf(u: int, m: int, n: int) -> float:
    """P(U <= u) under the null for samples of sizes m and n without ties (exact)."""
    if u < 0:
        return 0.0
    counts = _u_counts(m, n)
    return float(counts[: u + 1].sum() / counts.sum())


def hodges_lehmann(a, b, confidence: float = CONFIDENCE) -> Effect:
    """Hodges-Lehmann shift of a against b with its Mann-Whitney-based interval.

    The estimate is the median of the m*n differences a_i - b_j; the interval is
    [D_(k), D_(mn+1-k)] of the sorted differences, with k the largest integer such that
    P(U <= k - 1) <= (1 - confidence) / 2. Exact when m*n <= ``EXACT_MAX_PAIRS`` and no
    value is tied, otherwise from the normal approximation of U. When the samples are too
    small for any order statistic to reach the confidence level, the interval is
    (-inf, inf) and ``reason`` says so.
    """
    x, y = _clean(a), _clean(b)
    if x.size == 0 or y.size == 0:
        return Effect(math.nan, math.nan, math.nan, HODGES_LEHMANN_EXACT, "a group has no trials run")
    m, n = x.size, y.size
    diffs = np.sort((x[:, None] - y[None, :]).ravel())
    est = float(np.median(diffs))
    total = m * n
    tail = (1.0 - confidence) / 2.0
    pooled = np.concatenate([x, y])
    ties = np.unique(pooled).size < pooled.size
    if total <= EXACT_MAX_PAIRS and not ties:
        method = HODGES_LEHMANN_EXACT
        counts = _u_counts(m, n)
        cdf = np.cumsum(counts) / counts.sum()
        # k - 1 is the largest u with P(U <= u) <= tail; k = 0 when even P(U <= 0) exceeds it.
        k = int(np.searchsorted(cdf, tail * (1 + 1e-12), side="right"))
    else:
        method = HODGES_LEHMANN_NORMAL
        _, tie_counts = np.unique(pooled, return_counts=True)
        N = m + n
        var = m * n / 12.0 * ((N + 1) - np.sum(tie_counts**3 - tie_counts) / (N * (N - 1)))
        k = int(math.floor(total / 2.0 + 0.5 - z_value(confidence) * math.sqrt(max(var, 0.0))))
    if k < 1:
        return Effect(est, -math.inf, math.inf, method,
                      f"too few trials ({m} and {n}) for a {confidence:.0%} Mann-Whitney interval")
    return Effect(est, float(diffs[k - 1]), float(diffs[total - k]), method)


__all__ = [
    "Effect",
    "HODGES_LEHMANN_EXACT",
    "HODGES_LEHMANN_NORMAL",
    "NEWCOMBE",
    "WELCH_INTERVAL",
    "hodges_lehmann",
    "mann_whitney_cdf",
    "mean_difference",
    "rate_difference",
]
