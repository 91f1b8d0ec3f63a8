"""Small statistical building blocks of the report: intervals, spreads and tests.

Everything here is a pure function of numbers; no DataFrames, no plotting. The report
states which method produced each number, so every function here has one name that the
report and ``summary.json`` use for it (``WILSON``, ``WELCH``, ...).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import stats as _st

CONFIDENCE = 0.95
WILSON = "wilson score interval"
FISHER = "Fisher's exact test (two-sided)"
WELCH = "Welch's t-test (two-sided)"
MANN_WHITNEY = "Mann-Whitney U test (two-sided)"
CONTINUOUS_TESTS = {"welch": WELCH, "mannwhitney": MANN_WHITNEY}


@lru_cache(maxsize=64)
def z_value(confidence: float = CONFIDENCE) -> float:
    """Two-sided standard-normal quantile for ``confidence`` (1.959964 for 95 %)."""
    return float(_st.norm.ppf(0.5 + confidence / 2.0))


def wilson_interval(successes, trials, confidence: float = CONFIDENCE):
    """Wilson score interval for a binomial proportion, vectorised.

    Returns ``(low, high)`` arrays (or floats for scalar input). Where ``trials`` is 0
    the proportion is undefined and both bounds are NaN. Unlike the Wald interval it
    stays inside [0, 1] and does not collapse to a point at 0/n or n/n, which matters
    here: 5/5 is the most common push result.
    """
    k = np.asarray(successes, dtype=float)
    n = np.asarray(trials, dtype=float)
    z = z_value(confidence)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        denom = 1.0 + z * z / n
        centre = (p + z * z / (2.0 * n)) / denom
        half = z / denom * np.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
        low = np.where(n > 0, np.clip(centre - half, 0.0, 1.0), np.nan)
        high = np.where(n > 0, np.clip(centre + half, 0.0, 1.0), np.nan)
    if low.ndim == 0:
        return float(low), float(high)
    return low, high


def sample_std(values) -> float:
    """Sample standard deviation (ddof=1); NaN with fewer than two values (never 0)."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    return float(np.std(v, ddof=1)) if v.size >= 2 else math.nan


@dataclass(frozen=True)
class TestResult:
    """The outcome of one two-group test, as the report shows it."""

    test: str
    statistic: float
    p_value: float
    note: str = ""


def fisher_exact(successes_a: int, trials_a: int, successes_b: int, trials_b: int) -> TestResult:
    """Fisher's exact test on the 2x2 table (success, failure) x (group a, group b).

    The statistic is the sample odds ratio (may be 0 or inf). With an empty group the
    test is undefined and the p-value is NaN.
    """
    if trials_a <= 0 or trials_b <= 0:
        return TestResult(FISHER, math.nan, math.nan, "a group has no trials run")
    table = [[successes_a, trials_a - successes_a], [successes_b, trials_b - successes_b]]
    res = _st.fisher_exact(table, alternative="two-sided")
    return TestResult(FISHER, float(res.statistic), float(res.pvalue))


def fisher_exact_tests(tables) -> list[TestResult]:
    """:func:`fisher_exact` of each table (ka, na, kb, nb): those with trials on both sides in
    one call of :func:`fisher_exact_many` (the same numbers), the others one by one (they
    carry a note)."""
    tables = [tuple(int(x) for x in t) for t in tables]
    both = [i for i, (_, na, _, nb) in enumerate(tables) if na > 0 and nb > 0]
    some = set(both)
    out = [None if i in some else fisher_exact(*t) for i, t in enumerate(tables)]
    if both:
        odds, p = fisher_exact_many(*np.array([tables[i] for i in both], dtype=np.int64).T)
        for i, o, pv in zip(both, odds, p):
            out[i] = TestResult(FISHER, float(o), float(pv))
    return out


def fisher_exact_many(successes_a, trials_a, successes_b, trials_b) -> tuple[np.ndarray, np.ndarray]:
    """Fisher's exact test (two-sided) on many 2x2 tables at once: (odds ratios, p-values).

    The same tables and the same numbers as :func:`fisher_exact` on each table (scipy's
    algorithm: the tables no more probable than the observed one, found by a binary search
    on the other side of the mode), with the hypergeometric probabilities of all tables
    computed in a few vectorised calls instead of some twenty scalar calls per table. A
    table with an empty group gives NaN for both.
    """
    ka, na, kb, nb = (np.asarray(v, dtype=np.int64).ravel() for v in (successes_a, trials_a, successes_b, trials_b))
    odds = np.full(ka.shape, math.nan)
    p = np.full(ka.shape, math.nan)
    ok = (na > 0) & (nb > 0)
    c00, c01, c10, c11 = ka[ok], na[ok] - ka[ok], kb[ok], nb[ok] - kb[ok]
    if c00.size == 0:
        return odds, p
    hyper = _st.hypergeom
    n1, n2, n = c00 + c01, c10 + c11, c00 + c10
    total = n1 + n2
    with np.errstate(divide="ignore", invalid="ignore"):
        o = np.where((c10 > 0) & (c01 > 0), (c00 * c11) / np.where(c10 * c01 > 0, c10 * c01, 1), np.inf)
    pv = np.full(c00.shape, math.nan)
    # a row or column of zeros: p = 1 and the odds ratio undefined
    degenerate = (n == 0) | (n == total) | (n1 == 0) | (n2 == 0)
    o[degenerate] = math.nan
    pv[degenerate] = 1.0
    live = ~degenerate
    # int((n + 1) * (n1 + 1) / (n1 + n2 + 2)) as scipy computes it, in floating point
    mode = np.trunc((n + 1) * (n1 + 1) / (total + 2)).astype(np.int64)
    args = (total, n1, n)
    pexact = np.where(live, hyper.pmf(c00, *args), 1.0)
    pmode = np.where(live, hyper.pmf(mode, *args), 1.0)
    eps = 1e-14
    gamma = 1 + eps
    with np.errstate(divide="ignore", invalid="ignore"):
        at_mode = np.abs(pexact - pmode) / np.maximum(pexact, pmode) <= eps
    pv[live & at_mode] = 1.0
    todo = live & ~at_mode
    d = pexact * gamma
    lower = todo & (c00 < mode)
    upper = todo & ~(c00 < mode)
    plower = hyper.cdf(c00, *args)
    pupper = hyper.sf(c00 - 1, *args)
    lower_tail_only = lower & (hyper.pmf(n, *args) > d)
    upper_tail_only = upper & (hyper.pmf(0, *args) > d)
    pv[lower_tail_only] = plower[lower_tail_only]
    pv[upper_tail_only] = pupper[upper_tail_only]
    search_low = lower & ~lower_tail_only   # search the upper side [mode, n] of -pmf for -d
    search_up = upper & ~upper_tail_only    # search the lower side [0, mode] of pmf for d
    sign = np.where(search_low, -1.0, 1.0)
    lo = np.where(search_low, mode, 0)
    hi = np.where(search_low, n, mode)
    guess = _binary_search_many(lambda x: sign * hyper.pmf(x, *args), sign * d, lo, hi, search_low | search_up)
    pv[search_low] = (plower + hyper.sf(guess, *args))[search_low]
    pv[search_up] = (pupper + hyper.cdf(guess, *args))[search_up]
    pv = np.minimum(pv, 1.0)
    odds[ok], p[ok] = o, pv
    return odds, p


def _binary_search_many(a, d, lo, hi, active) -> np.ndarray:
    """scipy's binary search (the index i in [lo, hi] with a(i) <= d < a(i + 1)) for many searches.

    ``a`` maps an integer array to the values of every search at those indices; the
    searches not ``active`` are left alone (their result is meaningless).
    """
    lo, hi = lo.copy(), hi.copy()
    found = np.full(lo.shape, -1, dtype=np.int64)
    running = active & (lo < hi)
    while running.any():
        mid = lo + (hi - lo) // 2
        val = a(np.where(running, mid, 0))
        less, more = running & (val < d), running & (val > d)
        same = running & ~less & ~more
        lo = np.where(less, mid + 1, lo)
        hi = np.where(more, mid - 1, hi)
        found = np.where(same, mid, found)
        running = running & ~same & (lo < hi)
    val = a(np.where(active, lo, 0))
    end = np.where(val <= d, lo, lo - 1)
    return np.where(found >= 0, found, end)


_WELCH_LAST: list = [None, None]
#: scipy's ``ttest_ind`` without its NaN-policy and broadcasting wrapper (the same function
#: underneath; about half of a call on small samples). The public function where scipy has none.
_TTEST_IND = getattr(_st.ttest_ind, "__wrapped__", _st.ttest_ind)


def welch_ttest(x: np.ndarray, y: np.ndarray):
    """``scipy.stats.ttest_ind(x, y, equal_var=False)`` for 1-D float arrays without NaN, each of
    at least two values; the last result kept.

    The verdict asks for Welch's test and for its interval of the same two samples one after
    the other (:func:`continuous_test`, :func:`sawbench.report.stats.effects.mean_difference`):
    the second call returns the first's result instead of computing it again. The samples
    are matched by their bytes, so the result is exactly the one scipy gives. The callers
    drop NaN and check the sizes first, which is all scipy's wrapper would do for such
    samples (``tests/report/test_report_fast_paths.py`` checks the numbers against the
    public function).
    """
    key = (x.tobytes(), y.tobytes())
    if _WELCH_LAST[0] != key:
        _WELCH_LAST[:] = [key, _TTEST_IND(x, y, equal_var=False)]
    return _WELCH_LAST[1]


def continuous_test(a, b, kind: str = "welch") -> TestResult:
    """Compare two samples with Welch's t-test (``kind="welch"``) or Mann-Whitney U.

    Needs at least two values per group; otherwise the p-value is NaN and ``note``
    says why. Two constant, identical samples give p = 1 (no evidence of a difference)
    rather than the NaN scipy would return. Two constant samples with different values
    leave Welch's t undefined (a difference over a zero standard error): the statistic
    and p-value are NaN and ``note`` says so; the difference itself is still reported by
    the caller. (Mann-Whitney needs no variance and is computed as usual.)
    """
    if kind not in CONTINUOUS_TESTS:
        raise ValueError(f"unknown test {kind!r}; available: {', '.join(CONTINUOUS_TESTS)}")
    name = CONTINUOUS_TESTS[kind]
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    x, y = x[~np.isnan(x)], y[~np.isnan(y)]
    if x.size < 2 or y.size < 2:
        return TestResult(name, math.nan, math.nan, "fewer than 2 trials in a group")
    if kind == "welch":
        if np.ptp(x) == 0 and np.ptp(y) == 0:
            if x[0] == y[0]:
                return TestResult(name, 0.0, 1.0, "both groups constant and equal")
            return TestResult(name, math.nan, math.nan,
                              "both groups constant with different values: Welch's t is undefined (zero variance)")
        res = welch_ttest(x, y)
    else:
        res = _st.mannwhitneyu(x, y, alternative="two-sided")
    return TestResult(name, float(res.statistic), float(res.pvalue))


def holm_adjust(p_values) -> np.ndarray:
    """Holm-Bonferroni adjusted p-values (NaN entries are ignored and stay NaN)."""
    p = np.asarray(p_values, dtype=float)
    out = np.full_like(p, np.nan)
    ok = np.flatnonzero(~np.isnan(p))
    m = ok.size
    if m == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    running = 0.0
    for rank, idx in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[idx]))
        out[idx] = running
    return out
