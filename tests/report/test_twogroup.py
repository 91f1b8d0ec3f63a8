"""Two-group comparisons whose interval inverts their test: checked against scipy, statsmodels and brute force."""
import itertools
import math

import numpy as np
import pytest
from scipy import optimize
from scipy import stats as st
from statsmodels.stats import proportion as sm_proportion

from sawbench.report.stats import twogroup
from sawbench.report.stats.mannwhitney import mw_interval, mw_pvalue
from sawbench.report.stats.proportions import constrained_proportions, score_interval, score_pvalue


def test_welch_matches_scipy_and_its_interval_excludes_zero_exactly_when_p_is_below_the_level():
    rng = np.random.default_rng(0)
    x, y = rng.normal(1.0, 0.3, 7), rng.normal(1.3, 0.5, 9)
    res = twogroup.welch(x, y)
    ref = st.ttest_ind(x, y, equal_var=False)
    assert res.p_value == pytest.approx(ref.pvalue, rel=1e-12) and res.estimate == pytest.approx(x.mean() - y.mean())
    for level in (0.9, 0.95, 0.99, 0.999):
        ci = ref.confidence_interval(level)
        assert res.interval(level) == pytest.approx((ci.low, ci.high))
        lo, hi = res.interval(level)
        assert (lo > 0 or hi < 0) == (res.p_value < 1 - level)


def test_welch_detectable_effect_has_the_stated_power_by_simulation():
    """At the smallest detectable difference, Welch's test rejects in about 80 % of replicates."""
    rng = np.random.default_rng(1)
    x, y = rng.normal(0, 1, 8), rng.normal(0, 1, 8)
    d = twogroup.welch(x, y).detectable(0.95)
    sd = math.sqrt((x.var(ddof=1) + y.var(ddof=1)) / 2)
    hits = 0
    for _ in range(2000):
        a, b = rng.normal(d, sd, 8), rng.normal(0, sd, 8)
        hits += st.ttest_ind(a, b, equal_var=False).pvalue < 0.05
    assert 0.72 <= hits / 2000 <= 0.86  # the formula uses the df of the observed samples: approximate


def _brute_mw(x, y):
    """Two-sided exact permutation p-value of the rank sum with midranks, by enumeration."""
    pooled = np.concatenate([x, y])
    r = st.rankdata(pooled)
    w = r[: len(x)].sum()
    sums = np.array([r[list(c)].sum() for c in itertools.combinations(range(len(pooled)), len(x))])
    lower, upper = np.mean(sums <= w + 1e-9), np.mean(sums >= w - 1e-9)
    return min(1.0, 2 * min(lower, upper))


@pytest.mark.parametrize("x, y", [
    ([1, 1, 1, 2, 2], [0, 0, 1, 1, 1]),          # heavy ties: the normal approximation says 0.075
    ([1, 1, 1, 1, 1], [0, 0, 0, 0, 0]),          # all tied within each side: exact 2/252 = 0.0079
    ([3.1, 2.2, 5.0, 4.4], [1.0, 0.5, 2.2, 0.7, 1.1]),
])
def test_mann_whitney_is_exact_with_ties(x, y):
    x, y = np.array(x, float), np.array(y, float)
    p, _, exact = mw_pvalue(x, y)
    assert exact and p == pytest.approx(_brute_mw(x, y), rel=1e-12)


def test_mann_whitney_without_ties_equals_scipy_exact_and_the_interval_inverts_the_test():
    rng = np.random.default_rng(2)
    x, y = rng.normal(0, 1, 6), rng.normal(0.8, 1, 7)
    res = twogroup.mann_whitney(x, y)
    assert res.p_value == pytest.approx(st.mannwhitneyu(x, y, method="exact").pvalue, rel=1e-12)
    for level in (0.8, 0.9, 0.95, 0.99):
        lo, hi = res.interval(level)
        for d in np.linspace(lo - 1, hi + 1, 41):   # inside: accepted; outside: rejected
            if abs(d - lo) < 1e-9 or abs(d - hi) < 1e-9:
                continue
            accepted = mw_pvalue(x - d, y)[0] >= 1 - level
            assert accepted == (lo < d < hi), (level, d)


def test_a_single_accepted_shift_is_not_printed_as_an_interval():
    x, y = np.ones(5), np.zeros(5)
    assert all(math.isnan(v) for v in mw_interval(x, y, 0.95))
    res = twogroup.mann_whitney(x, y)
    assert res.p_value == pytest.approx(2 / 252)


def _brute_constrained(ka, na, kb, nb, d):
    lo, hi = max(0.0, d), min(1.0, 1.0 + d)

    def nll(qa):
        qb = qa - d
        terms = [(ka, qa), (na - ka, 1 - qa), (kb, qb), (nb - kb, 1 - qb)]
        return -sum(c * math.log(max(q, 1e-300)) for c, q in terms if c)

    res = optimize.minimize_scalar(nll, bounds=(lo + 1e-12, hi - 1e-12), method="bounded", options={"xatol": 1e-12})
    return res.x


def test_score_test_constrained_proportions_are_the_maximum_likelihood_ones():
    rng = np.random.default_rng(3)
    for _ in range(200):
        na, nb = rng.integers(3, 60, 2)
        ka, kb = rng.integers(0, na + 1), rng.integers(0, nb + 1)
        d = float(rng.uniform(-0.9, 0.9))
        qa, _ = constrained_proportions(int(ka), int(na), int(kb), int(nb), d)
        assert qa == pytest.approx(_brute_constrained(int(ka), int(na), int(kb), int(nb), d), abs=1e-6)


def test_score_test_of_no_difference_equals_statsmodels():
    rng = np.random.default_rng(4)
    for _ in range(100):
        na, nb = rng.integers(3, 80, 2)
        ka, kb = int(rng.integers(0, na + 1)), int(rng.integers(0, nb + 1))
        if ka + kb in (0, na + nb):
            continue
        ref = sm_proportion.test_proportions_2indep(ka, na, kb, nb, method="score", compare="diff").pvalue
        assert score_pvalue(ka, na, kb, nb) == pytest.approx(ref, rel=1e-10)


def test_score_interval_inverts_the_test_even_at_zero_successes():
    for ka, na, kb, nb in ((0, 14, 10, 18), (16, 32, 8, 28), (24, 24, 3, 20)):
        for level in (0.9, 0.95, 0.995):
            lo, hi = score_interval(ka, na, kb, nb, level)
            assert -1 <= lo < ka / na - kb / nb < hi <= 1
            for end in (lo, hi):
                if -1 < end < 1:
                    assert score_pvalue(ka, na, kb, nb, end) == pytest.approx(1 - level, abs=1e-8)
            assert (lo > 0 or hi < 0) == (score_pvalue(ka, na, kb, nb) < 1 - level)


def test_untestable_comparisons_say_why():
    assert not twogroup.welch([1.0], [2.0, 3.0]).testable
    assert "fewer than 2 trials a side (1 and 2)" in twogroup.welch([1.0], [2.0, 3.0]).reason
    same = twogroup.welch([2.0, 2.0], [2.0, 2.0])
    assert not same.testable and same.identical
    both = twogroup.proportions(5, 5, 7, 7)
    assert not both.testable and both.identical and "survived" in both.reason
    assert math.isinf(twogroup.mann_whitney([1.0, 2.0], [3.0, 4.0]).detectable(0.95))  # 2 / C(4, 2) > 0.05
