"""Effect sizes against published values, hand formulas, enumeration and simulation."""
import math
from itertools import combinations

import numpy as np
import pytest
from scipy import stats as st
from statsmodels.stats.weightstats import CompareMeans, DescrStatsW

from sawbench.report.stats.effects import (
    HODGES_LEHMANN_EXACT,
    HODGES_LEHMANN_NORMAL,
    hodges_lehmann,
    mann_whitney_cdf,
    mean_difference,
    rate_difference,
)
from sawbench.report.stats.core import wilson_interval


# -- Newcombe ---------------------------------------------------------------------------------

@pytest.mark.parametrize("k1,n1,k2,n2,lo,hi", [
    (56, 70, 48, 80, 0.0524, 0.3339),   # Newcombe (1998), Stat Med 17:873, Table II, example (a), method 10
    (9, 10, 3, 10, 0.1705, 0.8090),     # example (b)
])
def test_newcombe_published_examples(k1, n1, k2, n2, lo, hi):
    e = rate_difference(k1, n1, k2, n2)
    assert e.estimate == pytest.approx(k1 / n1 - k2 / n2)
    assert (e.ci_low, e.ci_high) == pytest.approx((lo, hi), abs=5e-5)
    assert "Newcombe" in e.method


@pytest.mark.parametrize("k1,n1,k2,n2", [(5, 5, 0, 1), (3, 8, 7, 9), (0, 4, 0, 6), (12, 40, 30, 41), (1, 1, 1, 1)])
def test_newcombe_equals_the_hybrid_of_two_wilson_intervals(k1, n1, k2, n2):
    # Method 10 by hand: d -/+ sqrt of the squared distances to the Wilson bounds.
    p1, p2 = k1 / n1, k2 / n2
    l1, u1 = wilson_interval(k1, n1)
    l2, u2 = wilson_interval(k2, n2)
    d = p1 - p2
    lo = d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2)
    hi = d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)
    e = rate_difference(k1, n1, k2, n2)
    assert (e.ci_low, e.ci_high) == pytest.approx((lo, hi), abs=1e-12)


def test_newcombe_exact_coverage_by_enumeration():
    # Every outcome of two binomials (n = 20, p = 0.7 and 0.5), weighted by its probability.
    n, p1, p2 = 20, 0.7, 0.5
    cover = 0.0
    for k1 in range(n + 1):
        for k2 in range(n + 1):
            e = rate_difference(k1, n, k2, n)
            if e.ci_low <= p1 - p2 <= e.ci_high:
                cover += st.binom.pmf(k1, n, p1) * st.binom.pmf(k2, n, p2)
    assert 0.93 <= cover <= 0.98


def test_rate_difference_without_trials_says_why():
    e = rate_difference(0, 0, 3, 5)
    assert math.isnan(e.estimate) and math.isnan(e.ci_low) and e.reason


# -- Welch ------------------------------------------------------------------------------------

def test_welch_interval_by_hand_and_statsmodels():
    a, b = np.array([1.0, 2.0, 3.0, 4.5]), np.array([2.5, 3.5, 4.0, 6.0, 7.0])
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    half = st.t.ppf(0.975, df) * math.sqrt(va + vb)
    d = a.mean() - b.mean()
    e = mean_difference(a, b)
    assert e.estimate == pytest.approx(d)
    assert (e.ci_low, e.ci_high) == pytest.approx((d - half, d + half), rel=1e-12)
    sm = CompareMeans(DescrStatsW(a), DescrStatsW(b)).tconfint_diff(usevar="unequal")
    assert (e.ci_low, e.ci_high) == pytest.approx(sm, rel=1e-10)


def test_welch_interval_constant_samples_is_undefined_with_reason():
    e = mean_difference([0.10, 0.10], [0.11, 0.11])
    assert e.estimate == pytest.approx(-0.01)
    assert math.isnan(e.ci_low) and math.isnan(e.ci_high) and "constant" in e.reason
    one = mean_difference([1.0], [2.0, 3.0])
    assert math.isnan(one.ci_low) and "fewer than 2" in one.reason


def test_welch_interval_coverage_over_seeded_replications():
    rng = np.random.default_rng(12)
    hits = 0
    for _ in range(200):
        a = 1.00 + 0.03 * rng.standard_normal(5)
        b = 1.10 + 0.05 * rng.standard_normal(4)
        e = mean_difference(a, b)
        hits += e.ci_low <= -0.10 <= e.ci_high
    assert 0.91 <= hits / 200 <= 0.99


# -- Hodges-Lehmann ---------------------------------------------------------------------------

def test_mann_whitney_null_distribution_matches_brute_force_enumeration():
    m, n = 4, 5
    us = []
    for xs in combinations(range(m + n), m):  # ranks of x among m + n distinct values
        ys = [r for r in range(m + n) if r not in xs]
        us.append(sum(x > y for x in xs for y in ys))
    us = np.array(us)
    for u in range(m * n + 1):
        assert mann_whitney_cdf(u, m, n) == pytest.approx(np.mean(us <= u), abs=1e-15)


def test_hodges_lehmann_estimate_and_exact_interval_invert_the_test():
    x = np.array([1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30])
    y = np.array([0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29]) + 0.0001 * np.arange(9)
    e = hodges_lehmann(x, y)
    assert e.method == HODGES_LEHMANN_EXACT
    assert e.estimate == pytest.approx(np.median([a - b for a in x for b in y]))
    # The interval is the set of shifts the exact Mann-Whitney test does not reject at 5 %.
    eps = 1e-6
    for inside in (e.ci_low + eps, e.ci_high - eps):
        assert st.mannwhitneyu(x - inside, y, method="exact").pvalue > 0.05
    for outside in (e.ci_low - eps, e.ci_high + eps):
        assert st.mannwhitneyu(x - outside, y, method="exact").pvalue <= 0.05


def test_hodges_lehmann_too_small_gives_unbounded_interval_with_reason():
    e = hodges_lehmann([1.0, 2.0], [0.5, 1.2])  # smallest two-sided p with 2 and 2 is 1/3
    assert e.ci_low == -math.inf and e.ci_high == math.inf and "too few" in e.reason


def test_hodges_lehmann_normal_approximation_coverage():
    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(100):
        x = np.round(rng.standard_normal(60) + 0.5, 1)  # rounded: ties, so the normal branch
        y = np.round(rng.standard_normal(60), 1)
        e = hodges_lehmann(x, y)
        assert e.method == HODGES_LEHMANN_NORMAL
        hits += e.ci_low <= 0.5 <= e.ci_high
    assert hits >= 88
