import math

import numpy as np
import pytest
from scipy import stats as st

from sawbench.report.stats.core import (
    continuous_test,
    fisher_exact,
    holm_adjust,
    sample_std,
    wilson_interval,
)


@pytest.mark.parametrize("k,n", [(0, 1), (1, 1), (0, 5), (5, 5), (2, 3), (1, 2), (37, 100), (999, 1000)])
def test_wilson_matches_scipy_binomtest(k, n):
    ci = st.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_wilson_known_value_and_vectorised():
    # 5/5: the lower bound is n / (n + z^2) = 5 / (5 + 3.8415) = 0.5655 (closed form at p = 1).
    z2 = 1.959963984540054 ** 2
    lo, hi = wilson_interval(np.array([5, 0]), np.array([5, 4]))
    assert lo[0] == pytest.approx(5 / (5 + z2)) and hi[0] == pytest.approx(1.0)
    assert lo[1] == pytest.approx(0.0) and hi[1] == pytest.approx(z2 / (4 + z2))


def test_wilson_no_trials_is_undefined():
    lo, hi = wilson_interval(0, 0)
    assert math.isnan(lo) and math.isnan(hi)


def test_sample_std_is_ddof1_and_undefined_for_one_value():
    assert sample_std([1.0, 2.0, 3.0, 4.0]) == pytest.approx(math.sqrt(5 / 3))
    assert math.isnan(sample_std([3.0]))


def test_tests_name_themselves_and_match_scipy():
    a, b = [1.0, 2.0, 3.0, 4.5], [2.5, 3.5, 4.0, 6.0, 7.0]
    w = continuous_test(a, b, "welch")
    assert w.test.startswith("Welch") and w.p_value == pytest.approx(st.ttest_ind(a, b, equal_var=False).pvalue)
    u = continuous_test(a, b, "mannwhitney")
    assert u.test.startswith("Mann-Whitney") and u.p_value == pytest.approx(st.mannwhitneyu(a, b).pvalue)
    assert math.isnan(continuous_test([1.0], b).p_value)
    assert continuous_test([2.0, 2.0], [2.0, 2.0]).p_value == 1.0
    f = fisher_exact(5, 5, 0, 5)
    assert f.p_value == pytest.approx(2 / 252)  # two tables as extreme out of C(10,5) = 252
    assert math.isnan(fisher_exact(0, 0, 1, 2).p_value)


def test_holm_adjust_by_hand():
    adj = holm_adjust([0.01, 0.04, float("nan"), 0.03])
    # sorted 0.01, 0.03, 0.04 with m = 3: 0.03, max(0.03, 0.06) = 0.06, max(0.06, 0.04) = 0.06
    assert adj[0] == pytest.approx(0.03) and adj[3] == pytest.approx(0.06) and adj[1] == pytest.approx(0.06)
    assert math.isnan(adj[2])


def test_welch_two_constant_different_samples_is_undefined_not_zero():
    # 0.10, 0.10 against 0.11, 0.11: a difference over a zero standard error; no p-value exists.
    r = continuous_test([0.10, 0.10], [0.11, 0.11], "welch")
    assert math.isnan(r.p_value) and math.isnan(r.statistic)
    assert "constant" in r.note
    # Mann-Whitney needs no variance: every value of a is below every value of b, U = 0,
    # exact two-sided p = 2 / C(4, 2) = 1/3.
    u = continuous_test([0.10, 0.10], [0.11, 0.11], "mannwhitney")
    assert u.statistic == 0 and u.p_value == pytest.approx(st.mannwhitneyu([0.10, 0.10], [0.11, 0.11]).pvalue)
