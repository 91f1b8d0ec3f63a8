"""Two-group comparisons whose interval inverts their test, at any confidence level.

A verdict row makes a claim only when its Holm-adjusted p-value is small, and states its
interval at the level that decision was made at (:mod:`sawbench.report.verdict.claims`).
For the interval to agree with the decision, the interval must be the inversion of the
very test that gave the p-value: the set of effects the test would not reject at that
level. Each :class:`TwoGroup` therefore carries its p-value and a function from a level
to the interval, built from the same statistic and reference distribution:

- :func:`welch`: difference of means, Welch's t-test and its interval (scipy's
  ``ttest_ind(equal_var=False)``, whose ``confidence_interval(level)`` is the inversion);
- :func:`mann_whitney` (:mod:`sawbench.report.stats.mannwhitney`): the Hodges-Lehmann shift,
  the Mann-Whitney test (exact permutation distribution, ties included) and the shifts it
  does not reject;
- :func:`proportions`: difference of two success rates, the Miettinen-Nurminen score
  test and the interval that inverts it (:mod:`sawbench.report.stats.proportions`).

Each also gives the smallest effect its design could detect with 80 % power at a level
(:meth:`TwoGroup.detectable`), from the observed spread, so that "no detectable
difference" can be told from "too little data".

Rows that cannot be tested are :class:`TwoGroup` with ``testable`` False and a
``reason`` (fewer than two trials a side, no variance on either side), and rows whose
samples are the same values say so (``identical``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy import stats as _st

from sawbench.report.stats.core import MANN_WHITNEY, WELCH, welch_ttest

#: Power at which the smallest detectable effect is stated.
POWER = 0.8
WELCH_METHOD = "difference of means, Welch interval (Welch-Satterthwaite df)"
SCORE_TEST = "score test of two proportions (two-sided)"
SCORE_METHOD = "difference of success rates, Miettinen-Nurminen score interval"


def _undefined_interval(_level: float) -> tuple[float, float]:
    return math.nan, math.nan


def _undefined_mde(_level: float, _power: float = POWER) -> float:
    return math.nan


@dataclass(frozen=True)
class TwoGroup:
    """One comparison of group a against group b (``estimate`` is a minus b, or a / b)."""

    test: str
    method: str
    estimate: float
    p_value: float
    n_a: int
    n_b: int
    statistic: float = math.nan
    reason: str = ""
    #: False when no test is possible (``reason`` says why); the p-value is then NaN.
    testable: bool = True
    #: The two samples are the same values (trial by trial for push outcomes).
    identical: bool = False
    _interval: Callable[[float], tuple[float, float]] = field(default=_undefined_interval, repr=False)
    _mde: Callable[[float, float], float] = field(default=_undefined_mde, repr=False)

    def interval(self, level: float) -> tuple[float, float]:
        """The effects the test does not reject at significance 1 - ``level`` (NaN when untestable)."""
        if not self.testable:
            return math.nan, math.nan
        return self._interval(level)

    def detectable(self, level: float, power: float = POWER) -> float:
        """The smallest effect (in the estimate's units; a ratio for ratios) this design detects with
        probability ``power`` at significance 1 - ``level``; NaN where it cannot be said."""
        if not self.testable:
            return math.nan
        return self._mde(level, power)


def untestable(test: str, method: str, estimate: float, n_a: int, n_b: int, reason: str,
               identical: bool = False) -> TwoGroup:
    """A comparison that cannot be tested, with its reason."""
    return TwoGroup(test, method, estimate, math.nan, n_a, n_b, reason=reason, testable=False, identical=identical)


def _clean(values) -> np.ndarray:
    v = np.asarray(values, dtype=float).ravel()
    return v[~np.isnan(v)]


def _identical(x: np.ndarray, y: np.ndarray) -> bool:
    return x.size == y.size and bool(np.array_equal(np.sort(x), np.sort(y)))


def _few(test: str, method: str, x: np.ndarray, y: np.ndarray, estimate: float,
         needs_variance: bool = True) -> TwoGroup | None:
    """The untestable cases of a continuous comparison (None when testable). A rank test needs no
    variance: two constant sides with different values are as far apart as ranks can be."""
    if x.size == 0 or y.size == 0:
        return untestable(test, method, math.nan, x.size, y.size, "a side has no trials run")
    if x.size < 2 or y.size < 2:
        return untestable(test, method, estimate, x.size, y.size,
                          f"fewer than 2 trials a side ({x.size} and {y.size})")
    if np.ptp(x) == 0 and np.ptp(y) == 0 and (needs_variance or x[0] == y[0]):
        if x[0] == y[0]:
            return untestable(test, method, estimate, x.size, y.size,
                              "every trial of both sides gave the same value", identical=True)
        return untestable(test, method, estimate, x.size, y.size,
                          "both sides constant (no variance to judge the difference by)")
    return None


def welch(a, b) -> TwoGroup:
    """Mean of a minus mean of b with Welch's test and interval (see the module docstring)."""
    x, y = _clean(a), _clean(b)
    est = float(x.mean() - y.mean()) if x.size and y.size else math.nan
    early = _few(WELCH, WELCH_METHOD, x, y, est)
    if early is not None:
        return early
    res = welch_ttest(x, y)
    va, vb = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se = math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1))

    def interval(level: float) -> tuple[float, float]:
        ci = res.confidence_interval(level)
        return float(ci.low), float(ci.high)

    def mde(level: float, power: float = POWER) -> float:
        return float((_st.t.ppf(0.5 + level / 2.0, df) + _st.t.ppf(power, df)) * se)

    return TwoGroup(WELCH, WELCH_METHOD, est, float(res.pvalue), x.size, y.size, statistic=float(res.statistic),
                    identical=_identical(x, y), _interval=interval, _mde=mde)


def mann_whitney(a, b) -> TwoGroup:
    """Hodges-Lehmann shift of a against b with the Mann-Whitney test and the shifts it accepts."""
    from sawbench.report.stats.mannwhitney import HL_METHOD, hl_estimate, mw_interval, mw_pvalue

    x, y = _clean(a), _clean(b)
    est = hl_estimate(x, y) if x.size and y.size else math.nan
    early = _few(MANN_WHITNEY, HL_METHOD, x, y, est, needs_variance=False)
    if early is not None:
        return early
    p, u, exact = mw_pvalue(x, y)
    scale = _pooled_sd(x, y)

    def mde(level: float, power: float = POWER) -> float:
        if 2.0 / math.comb(x.size + y.size, x.size) >= 1.0 - level:
            return math.inf  # even the most extreme split of the ranks is not significant at this level
        # normal-theory efficiency of the Mann-Whitney test (3 / pi): an approximation
        z = _st.norm.ppf(0.5 + level / 2.0) + _st.norm.ppf(power)
        return float(z * scale * math.sqrt(math.pi / 3.0 * (1.0 / x.size + 1.0 / y.size)))

    method = HL_METHOD + ("" if exact else " (normal approximation with tie correction)")
    return TwoGroup(MANN_WHITNEY, method, est, p, x.size, y.size, statistic=u, identical=_identical(x, y),
                    _interval=lambda level: mw_interval(x, y, level), _mde=mde)


def _pooled_sd(x: np.ndarray, y: np.ndarray) -> float:
    ss = ((x - x.mean()) ** 2).sum() + ((y - y.mean()) ** 2).sum()
    return math.sqrt(ss / max(1, x.size + y.size - 2))


def proportions(successes_a: int, trials_a: int, successes_b: int, trials_b: int) -> TwoGroup:
    """Success rate of a minus that of b: the score test and the score interval inverting it."""
    from sawbench.report.stats.proportions import score_interval, score_pvalue, score_statistic

    ka, na, kb, nb = int(successes_a), int(trials_a), int(successes_b), int(trials_b)
    if na <= 0 or nb <= 0:
        return untestable(SCORE_TEST, SCORE_METHOD, math.nan, na, nb, "a side has no trials run")
    for k, n, side in ((ka, na, "a"), (kb, nb, "b")):
        if not 0 <= k <= n:
            raise ValueError(f"group {side}: {k} successes out of {n} trials")
    est = ka / na - kb / nb
    if (ka in (0, na)) and (kb in (0, nb)) and (ka / na == kb / nb):
        return untestable(SCORE_TEST, SCORE_METHOD, est, na, nb,
                          "every trial of both sides " + ("survived" if ka == na else "fell"), identical=True)
    pooled = (ka + kb) / (na + nb)

    def mde(level: float, power: float = POWER) -> float:
        z = _st.norm.ppf(0.5 + level / 2.0) + _st.norm.ppf(power)
        return float(min(1.0, z * math.sqrt(pooled * (1 - pooled) * (1.0 / na + 1.0 / nb))))

    return TwoGroup(SCORE_TEST, SCORE_METHOD, est, score_pvalue(ka, na, kb, nb), na, nb,
                    statistic=score_statistic(ka, na, kb, nb),
                    _interval=lambda level: score_interval(ka, na, kb, nb, level), _mde=mde)


__all__ = ["POWER", "TwoGroup", "mann_whitney", "proportions", "untestable", "welch"]
