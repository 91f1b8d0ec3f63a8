"""Holm's adjustment, the level each row is stated at, and the claims."""
import math

import numpy as np
import pytest
from statsmodels.stats.multitest import multipletests

from sawbench.report.verdict.claims import claim_of, holm_levels


def test_holm_adjusted_p_values_equal_statsmodels():
    rng = np.random.default_rng(0)
    for m in (1, 2, 5, 13, 40):
        p = rng.uniform(0, 0.2, m) ** 2
        adjusted, _ = holm_levels(p)
        assert adjusted == pytest.approx(multipletests(p, method="holm")[1], rel=1e-12)


def _holm_rejects(p, alpha=0.05):
    """Holm's step-down written out: reject the sorted p-values while p_(i) <= alpha / (m - i)."""
    order = np.argsort(p, kind="stable")
    reject = np.zeros(len(p), bool)
    for i, idx in enumerate(order):
        if p[idx] > alpha / (len(p) - i):
            break
        reject[idx] = True
    return reject


def test_a_row_is_significant_at_its_level_exactly_when_holm_rejects_it():
    rng = np.random.default_rng(1)
    assert list(_holm_rejects(np.array([0.01, 0.04, 0.03]))) == list(
        multipletests([0.01, 0.04, 0.03], method="holm")[0])  # the written-out rule is statsmodels'
    for _ in range(300):
        p = rng.uniform(0, 0.1, rng.integers(1, 15)) ** rng.uniform(1, 3)
        adjusted, levels = holm_levels(p)
        reject = _holm_rejects(p)
        # an interval that inverts the row's test at level L excludes no difference iff p < 1 - L
        assert list(p < 1 - levels) == list(reject)
        assert list(adjusted < 0.05) == list(reject)


def test_levels_of_the_first_rows_are_bonferronis():
    adjusted, levels = holm_levels([0.001, 0.3, 0.5])
    assert levels[0] == pytest.approx(1 - 0.05 / 3)         # the smallest p of three: alpha / 3
    assert adjusted[0] == pytest.approx(0.003)
    nan_adj, nan_level = holm_levels([math.nan, 0.01])
    assert math.isnan(nan_adj[0]) and math.isnan(nan_level[0]) and nan_adj[1] == pytest.approx(0.01)


@pytest.mark.parametrize("testable, identical, in_family, p, holm, claim", [
    (True, False, True, 0.001, 0.01, "finding"),
    (True, False, True, 0.01, 0.2, "suggestive"),
    (True, False, False, 0.001, math.nan, "suggestive"),   # outside the family: never a finding
    (True, False, True, 0.3, 1.0, "no_difference"),
    (True, True, True, 1.0, 1.0, "identical"),
    (False, False, False, math.nan, math.nan, "cannot_tell"),
    (False, True, False, math.nan, math.nan, "identical"),
])
def test_claims(testable, identical, in_family, p, holm, claim):
    assert claim_of(testable, identical, in_family, p, holm) == claim
