"""One-curve logistic fits of survival on impulse, and Fieller's interval for the impulse at a probability.

:func:`fit_logistic` fits logit P(success) = b0 + b1 * J to grouped binomial data by
Newton-Raphson with step halving; :func:`impulse_at` inverts the fitted curve;
:func:`fieller_interval` is Fieller's interval for that ratio of coefficients, which,
unlike the delta method, is unbounded when the slope is not clearly away from zero.
"""
from __future__ import annotations

import math

import numpy as np

from sawbench.report.stats.core import CONFIDENCE, z_value


def fit_logistic(impulse, trials, successes, max_iter: int = 100, tol: float = 1e-10):
    """Maximum-likelihood fit of logit p = b0 + b1 * x on grouped binomial data.

    Returns ``(b0, b1, cov)`` where ``cov`` is the 2x2 inverse observed information.
    The impulse is standardised internally for conditioning. Raises ``ArithmeticError``
    when Newton-Raphson does not converge (separation should be excluded beforehand).
    """
    x = np.asarray(impulse, float)
    n = np.asarray(trials, float)
    k = np.asarray(successes, float)
    mu, sd = np.average(x, weights=n), np.sqrt(np.cov(x, aweights=n)) if len(x) > 1 else 1.0
    sd = float(sd) if sd > 0 else 1.0
    X = np.column_stack([np.ones_like(x), (x - mu) / sd])
    beta = np.zeros(2)

    def loglik(b):
        eta = X @ b
        return float(np.sum(k * eta - n * np.logaddexp(0.0, eta)))

    ll = loglik(beta)
    for _ in range(max_iter):
        p = 1.0 / (1.0 + np.exp(-(X @ beta)))
        grad = X.T @ (k - n * p)
        info = (X * (n * p * (1 - p))[:, None]).T @ X
        step = np.linalg.solve(info, grad)
        t = 1.0
        while True:  # step halving keeps every iteration an ascent step
            cand = beta + t * step
            ll_c = loglik(cand)
            if ll_c >= ll - 1e-12 or t < 1e-8:
                break
            t /= 2
        beta, ll_prev, ll = cand, ll, ll_c
        if np.max(np.abs(t * step)) < tol or abs(ll - ll_prev) < tol * 1e-3:
            break
    else:
        raise ArithmeticError("logistic fit did not converge")
    p = 1.0 / (1.0 + np.exp(-(X @ beta)))
    info = (X * (n * p * (1 - p))[:, None]).T @ X
    cov_s = np.linalg.inv(info)
    # Back to the original impulse scale: b1 = a1/sd, b0 = a0 - a1*mu/sd.
    J = np.array([[1.0, -mu / sd], [0.0, 1.0 / sd]])
    b = J @ beta
    cov = J @ cov_s @ J.T
    return float(b[0]), float(b[1]), cov


def impulse_at(p: float, b0: float, b1: float) -> float:
    """The impulse where the fitted success probability equals ``p``."""
    return (math.log(p / (1 - p)) - b0) / b1


def fieller_interval(p: float, b0: float, b1: float, cov, confidence: float = CONFIDENCE):
    """Fieller's interval for J_p = (logit(p) - b0) / b1; ``(nan, nan)`` when unbounded.

    The interval is the set of J with (b0 + b1 J - L)^2 <= z^2 Var(b0 + b1 J), a
    quadratic inequality in J; it is a finite interval only when b1^2 > z^2 Var(b1).
    """
    z2 = z_value(confidence) ** 2
    c = b0 - math.log(p / (1 - p))
    v00, v01, v11 = cov[0][0], cov[0][1], cov[1][1]
    a = b1 * b1 - z2 * v11
    bq = 2.0 * (c * b1 - z2 * v01)
    cq = c * c - z2 * v00
    disc = bq * bq - 4 * a * cq
    if a <= 0 or disc < 0:
        return math.nan, math.nan
    r = math.sqrt(disc)
    lo, hi = sorted(((-bq - r) / (2 * a), (-bq + r) / (2 * a)))
    return lo, hi


__all__ = ["fieller_interval", "fit_logistic", "impulse_at"]
