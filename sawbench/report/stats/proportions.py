"""The Miettinen-Nurminen score test of a difference of two proportions, and the interval that inverts it.

For successes k_a of n_a and k_b of n_b and a hypothesised difference d = p_a - p_b, the
score statistic is

    z(d) = (k_a / n_a - k_b / n_b - d) / sqrt(V(d)),
    V(d) = [q_a (1 - q_a) / n_a + q_b (1 - q_b) / n_b] * N / (N - 1),

with (q_a, q_b) the maximum-likelihood proportions under q_a - q_b = d (the root of
Farrington and Manning's cubic) and N = n_a + n_b (Miettinen and Nurminen's variance
correction). The two-sided p-value is 2 (1 - Phi(|z|)); the interval at a level is every d
in [-1, 1] whose p-value is at least 1 - level, so it excludes 0 exactly when the test of
d = 0 rejects.

statsmodels computes the statistic for d = 0 (the pooled proportion; ``tests/report/
test_twogroup.py`` checks the two agree to 1e-10), but not for other d, which the interval
needs: its constrained proportions (``score_test_proportions_2indep``, 0.14) use the count
of group 0 where the cubic of Miettinen and Nurminen has its sample size, so they are not
the maximum-likelihood ones (a lower likelihood than the root used here), and they turn
NaN when a count is 0 or n (a controller that fell at every push). The root here is
Farrington and Manning's closed form with the arccos argument clipped to [-1, 1] and the
root to the proportions that exist, checked in the tests against a numeric maximisation
of the likelihood.
"""
from __future__ import annotations

import math

from scipy import optimize
from scipy.special import ndtr


def constrained_proportions(ka: int, na: int, kb: int, nb: int, d: float) -> tuple[float, float]:
    """The maximum-likelihood (q_a, q_b) with q_a - q_b = d (Farrington and Manning's closed form)."""
    pa, pb = ka / na, kb / nb
    theta = nb / na
    a = 1.0 + theta
    b = -(1.0 + theta + pa + theta * pb + d * (theta + 2.0))
    c = d * d + d * (2.0 * pa + theta + 1.0) + pa + theta * pb
    e = -pa * d * (1.0 + d)
    v = b**3 / (27.0 * a**3) - b * c / (6.0 * a**2) + e / (2.0 * a)
    s = b * b / (9.0 * a * a) - c / (3.0 * a)
    u = math.copysign(math.sqrt(max(s, 0.0)), v) if v != 0 else math.sqrt(max(s, 0.0))
    if u == 0:
        qa = -b / (3.0 * a)
    else:
        w = (math.pi + math.acos(max(-1.0, min(1.0, v / u**3)))) / 3.0
        qa = 2.0 * u * math.cos(w) - b / (3.0 * a)
    lo, hi = max(0.0, d), min(1.0, 1.0 + d)
    qa = min(max(qa, lo), hi)
    return qa, qa - d


def score_statistic(ka: int, na: int, kb: int, nb: int, d: float = 0.0) -> float:
    """z(d) of the module docstring (+-inf when the constrained variance is 0 and the estimate is not d)."""
    qa, qb = constrained_proportions(ka, na, kb, nb, d)
    N = na + nb
    var = (qa * (1.0 - qa) / na + qb * (1.0 - qb) / nb) * N / (N - 1.0)
    diff = ka / na - kb / nb - d
    if var <= 0.0:
        return 0.0 if abs(diff) < 1e-15 else math.copysign(math.inf, diff)
    return diff / math.sqrt(var)


def score_pvalue(ka: int, na: int, kb: int, nb: int, d: float = 0.0) -> float:
    """Two-sided p-value of the score test of p_a - p_b = d."""
    z = score_statistic(ka, na, kb, nb, d)
    return float(2.0 * ndtr(-abs(z)))


def score_interval(ka: int, na: int, kb: int, nb: int, level: float) -> tuple[float, float]:
    """Every difference whose score test has a p-value of at least 1 - ``level`` (see the module docstring)."""
    alpha = 1.0 - level
    est = ka / na - kb / nb
    f = lambda d: score_pvalue(ka, na, kb, nb, d) - alpha  # noqa: E731
    eps = 1e-12
    lo = -1.0 if f(-1.0 + eps) >= 0 else optimize.brentq(f, -1.0 + eps, est, xtol=1e-12)
    hi = 1.0 if f(1.0 - eps) >= 0 else optimize.brentq(f, est, 1.0 - eps, xtol=1e-12)
    return float(lo), float(hi)


__all__ = ["constrained_proportions", "score_interval", "score_pvalue", "score_statistic"]
