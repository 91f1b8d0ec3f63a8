"""The Mann-Whitney test with ties, and the Hodges-Lehmann shift with the interval that inverts it.

The test statistic is the rank sum of group a with midranks for tied values. Its null
distribution is the permutation distribution given the observed values (every way of
choosing which ``m`` of the ``N = m + n`` values are a's equally likely), counted exactly
by dynamic programming over the doubled midranks (integers) for ``N <= EXACT_MAX_N``:
ties included, so heavy ties give the exact p-value rather than the normal
approximation's (0.008 exactly where the approximation says 0.004, for example). Larger
samples use the normal approximation with the tie-corrected variance and a continuity
correction. The two-sided p-value is twice the smaller tail, at most 1 (scipy's
convention; the same as scipy's exact test when there are no ties).

The interval of the shift: the shifts ``d`` for which the test of ``a - d`` against ``b``
has a p-value of at least 1 - ``level`` (not rejected), so that it excludes 0 exactly
when the test rejects at that level. The p-value as a function of ``d`` changes only at
the pairwise differences a_i - b_j, so it is evaluated at each distinct difference and
between consecutive ones; the interval runs from the first accepted place to the last.
When only a single shift is accepted (possible with heavy ties) there is no interval
(NaN, and the caller says so).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy import stats as _st

HL_METHOD = "Hodges-Lehmann shift, interval inverting the Mann-Whitney test (exact with ties)"
#: Largest total sample size whose permutation distribution is counted exactly.
EXACT_MAX_N = 40
#: Most candidate shifts evaluated one by one; beyond, each bound is found by bisection.
SCAN_MAX = 400


def hl_estimate(x: np.ndarray, y: np.ndarray) -> float:
    """The Hodges-Lehmann shift: the median of all differences x_i - y_j."""
    return float(np.median((np.asarray(x, float)[:, None] - np.asarray(y, float)[None, :]).ravel()))


def _doubled_midranks(values: np.ndarray) -> np.ndarray:
    """2 x the midranks of ``values`` (integers), in the order of ``values``."""
    return np.rint(2.0 * _st.rankdata(values, method="average")).astype(np.int64)


@lru_cache(maxsize=512)
def _rank_sum_counts(ranks2: tuple[int, ...], m: int) -> tuple[np.ndarray, int]:
    """Ways of choosing ``m`` of the doubled ranks ``ranks2`` with each doubled sum: (counts, offset).

    ``counts[s - offset]`` is the number of subsets of size m whose doubled ranks sum to s.
    """
    r = np.asarray(ranks2, dtype=np.int64)
    top = int(np.sort(r)[-m:].sum()) if m else 0
    low = int(np.sort(r)[:m].sum()) if m else 0
    dp = np.zeros((m + 1, top + 1))
    dp[0, 0] = 1.0
    for k, v in enumerate(r):
        hi = min(k + 1, m)
        # add item v to the subsets of size j - 1 (from the largest j down: each item used once)
        dp[1:hi + 1, v:] += dp[0:hi, : top + 1 - v].copy()
    return dp[m, low:].copy(), low


def mw_pvalue(x: np.ndarray, y: np.ndarray) -> tuple[float, float, bool]:
    """Two-sided p-value of the Mann-Whitney test of x against y: (p, U of x, exact?)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    m, n = x.size, y.size
    pooled = np.concatenate([x, y])
    ranks2 = _doubled_midranks(pooled)
    w2 = int(ranks2[:m].sum())                       # doubled rank sum of x
    u = w2 / 2.0 - m * (m + 1) / 2.0
    if m + n <= EXACT_MAX_N:
        counts, offset = _rank_sum_counts(tuple(sorted(ranks2.tolist())), m)
        total = counts.sum()
        idx = w2 - offset
        lower = counts[: idx + 1].sum() / total
        upper = counts[idx:].sum() / total
        return float(min(1.0, 2.0 * min(lower, upper))), u, True
    return _normal_pvalue(x, np.sort(y), u)


def _normal_pvalue(x: np.ndarray, y_sorted: np.ndarray, u: float | None = None) -> tuple[float, float, bool]:
    """The normal approximation (tie-corrected variance, continuity correction): (p, U of x, False)."""
    m, n = x.size, y_sorted.size
    if u is None:  # U counted by binary search: the pairs with x above y, ties a half
        below = np.searchsorted(y_sorted, x, "left")
        u = float(below.sum() + 0.5 * (np.searchsorted(y_sorted, x, "right") - below).sum())
    _, ties = np.unique(np.concatenate([x, y_sorted]), return_counts=True)
    N = m + n
    var = m * n / 12.0 * ((N + 1) - np.sum(ties**3 - ties) / (N * (N - 1)))
    if var <= 0:
        return 1.0, u, False
    z = max(0.0, abs(u - m * n / 2.0) - 0.5) / math.sqrt(var)
    return float(min(1.0, 2.0 * _st.norm.sf(z))), u, False


def _candidates(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct differences, and the shifts to evaluate: below all, each difference, between
    consecutive ones, above all (in increasing order)."""
    d = np.unique((x[:, None] - y[None, :]).ravel())
    gap = max(1.0, float(np.ptp(d))) if d.size else 1.0
    after = np.append((d[:-1] + d[1:]) / 2.0, d[-1] + gap)   # between each difference and the next
    pts = np.empty(2 * d.size + 1)
    pts[0] = d[0] - gap
    pts[1::2], pts[2::2] = d, after
    return d, pts


def mw_interval(x: np.ndarray, y: np.ndarray, level: float) -> tuple[float, float]:
    """The shifts the Mann-Whitney test does not reject at significance 1 - ``level`` (see the module docstring)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    alpha = 1.0 - level
    d, pts = _candidates(x, y)
    accept = _accept(x, y, pts, alpha)
    if not accept.any():
        return math.nan, math.nan
    first, last = int(np.argmax(accept)), int(len(accept) - 1 - np.argmax(accept[::-1]))
    lo = -math.inf if first == 0 else pts[first] if first % 2 == 1 else pts[first - 1]
    hi = math.inf if last == len(pts) - 1 else pts[last] if last % 2 == 1 else pts[last + 1]
    if lo == hi:
        return math.nan, math.nan  # a single accepted shift: no interval
    return float(lo), float(hi)


def _accept(x: np.ndarray, y: np.ndarray, pts: np.ndarray, alpha: float) -> np.ndarray:
    """Whether the test of x - d against y accepts each shift d of ``pts``."""
    if x.size + y.size > EXACT_MAX_N:  # the normal approximation, with y sorted once
        y_sorted = np.sort(y)

        def ok(i: int) -> bool:
            return _normal_pvalue(x - pts[i], y_sorted)[0] >= alpha
    else:
        def ok(i: int) -> bool:
            return mw_pvalue(x - pts[i], y)[0] >= alpha

    if len(pts) <= SCAN_MAX:
        return np.array([ok(i) for i in range(len(pts))])
    # the p-value rises to a peak near the estimate and falls beyond it: bisect each side
    centre = int(np.searchsorted(pts, hl_estimate(x, y)))
    centre = min(max(centre, 0), len(pts) - 1)
    out = np.zeros(len(pts), bool)
    if not ok(centre):
        return out
    lo, hi = 0, centre          # first accepted index in [lo, centre]
    while lo < hi:
        mid = (lo + hi) // 2
        if ok(mid):
            hi = mid
        else:
            lo = mid + 1
    first = lo
    lo, hi = centre, len(pts) - 1   # last accepted index in [centre, hi]
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if ok(mid):
            lo = mid
        else:
            hi = mid - 1
    out[first:lo + 1] = True
    return out


__all__ = ["EXACT_MAX_N", "HL_METHOD", "hl_estimate", "mw_interval", "mw_pvalue"]
