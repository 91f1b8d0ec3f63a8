"""The vectorised Fisher test gives scipy's numbers on every table, and the textbook ones."""
import math
from fractions import Fraction

import numpy as np
import pytest
from scipy import stats as st

from sawbench.report.stats.core import fisher_exact, fisher_exact_many


def _same(x: float, y: float) -> bool:
    return (math.isnan(x) and math.isnan(y)) or x == y


def _tables() -> np.ndarray:
    small = [(ka, na, kb, nb) for na in range(0, 8) for nb in range(0, 8)
             for ka in range(na + 1) for kb in range(nb + 1)]
    rng = np.random.default_rng(12)
    big = []
    for _ in range(400):
        na, nb = (int(v) for v in rng.integers(1, 700, 2))
        big.append((int(rng.integers(0, na + 1)), na, int(rng.integers(0, nb + 1)), nb))
    # stop-at-first-failure shapes of the pooled push tests: nearly all successes
    big += [(n - f, n, n - g, n) for n in (96, 480, 2400) for f in range(4) for g in range(4)]
    return np.array(small + big)


def test_every_table_matches_scipy_exactly():
    tables = _tables()
    odds, p = fisher_exact_many(*tables.T)
    assert odds.shape == p.shape == (len(tables),)
    mismatches = []
    for (ka, na, kb, nb), o, pv in zip(tables.tolist(), odds, p):
        if na == 0 or nb == 0:
            ok = math.isnan(o) and math.isnan(pv)
        else:
            ref = st.fisher_exact([[ka, na - ka], [kb, nb - kb]], alternative="two-sided")
            ok = _same(float(ref.statistic), float(o)) and _same(float(ref.pvalue), float(pv))
        if not ok:
            mismatches.append((ka, na, kb, nb, o, pv))
    assert not mismatches, mismatches[:5]


def test_scalar_and_vectorised_agree():
    tables = _tables()[::7]
    odds, p = fisher_exact_many(*tables.T)
    for (ka, na, kb, nb), o, pv in zip(tables.tolist(), odds, p):
        r = fisher_exact(ka, na, kb, nb)
        assert _same(r.statistic, float(o)) and _same(r.p_value, float(pv))


def _p_by_hand(ka: int, na: int, kb: int, nb: int) -> float:
    """Sum of the hypergeometric probabilities no larger than the observed table's (exact fractions)."""
    n, k = na + nb, ka + kb
    lo, hi = max(0, k - nb), min(k, na)
    prob = {x: Fraction(math.comb(na, x) * math.comb(nb, k - x), math.comb(n, k)) for x in range(lo, hi + 1)}
    return float(sum(q for q in prob.values() if q <= prob[ka]))


@pytest.mark.parametrize("table", [(8, 10, 1, 6), (5, 5, 2, 5), (3, 8, 7, 9), (96, 100, 90, 100), (0, 4, 4, 4)])
def test_p_values_by_hand(table):
    _, p = fisher_exact_many(*np.array([table]).T)
    assert p[0] == pytest.approx(_p_by_hand(*table), rel=1e-12)


def test_by_hand_known_value_and_odds_ratio():
    # 8/10 against 1/6: p = 0.034965..., odds ratio (8 * 5) / (2 * 1) = 20
    odds, p = fisher_exact_many([8], [10], [1], [6])
    assert p[0] == pytest.approx(0.03496503496503497, rel=1e-12)
    assert odds[0] == 20.0


def test_empty_group_and_constant_margins():
    odds, p = fisher_exact_many([0, 3, 0], [0, 3, 4], [2, 5, 0], [4, 5, 5])
    assert math.isnan(odds[0]) and math.isnan(p[0])      # a group with no trials: undefined
    assert math.isnan(odds[1]) and p[1] == 1.0           # no failure anywhere: p = 1, odds undefined
    assert math.isnan(odds[2]) and p[2] == 1.0           # no success anywhere
