"""Maximum-likelihood fits of small grouped binomial logistic regressions, by IRLS.

The push comparison model (:mod:`sawbench.report.verdict.pushmodel`) fits about four logistic
regressions per pair of sides and direction: a campaign of five controllers on hardware
and in simulation asks for some 400 fits of a few dozen grouped rows each. A
general-purpose GLM (``statsmodels``) spends most of such a fit on setting up its model
and results objects; :func:`fit_logit` runs the same iteratively reweighted least
squares in a few array operations and returns only what the model needs.

It follows statsmodels' ``GLM(..., family=Binomial()).fit()`` step for step, so the two
agree to rounding (``tests/report/test_glm.py`` checks 1e-8 on coefficients and
log-likelihood): the start ``mu = (y + 1/2) / 2``, the weighted least-squares step on the
working response, the stopping rule (the deviance changes by at most ``tol`` between
iterations, at most ``max_iter`` iterations), and the log-likelihood including the
binomial coefficients. Like a statsmodels fit run with its ``PerfectSeparationWarning``
turned into an error, a fit whose fitted proportions all equal the observed ones
(perfect prediction: no finite estimate) is reported as not converged.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import gammaln
from statsmodels.tools.tools import pinv_extended

#: Machine epsilon: statsmodels keeps probabilities in [EPS, 1 - EPS] the same way.
EPS = np.finfo(float).eps


@dataclass(frozen=True)
class LogitFit:
    """The result of :func:`fit_logit`."""

    params: np.ndarray
    loglik: float
    converged: bool
    perfect_prediction: bool
    iterations: int


def _clip(p: np.ndarray) -> np.ndarray:
    return np.clip(p, EPS, 1.0 - EPS)


def _deviance(y: np.ndarray, n: np.ndarray, mu: np.ndarray) -> float:
    a = np.clip(y / (mu + 1e-20), EPS, np.inf)
    b = np.clip((1.0 - y) / (1.0 - mu + 1e-20), EPS, np.inf)
    return float(np.sum(2.0 * n * (y * np.log(a) + (1.0 - y) * np.log(b))))


def loglik(successes, trials, mu) -> float:
    """Binomial log-likelihood of ``successes`` out of ``trials`` at probabilities ``mu``.

    Includes the log binomial coefficients (as statsmodels' ``llf`` does), so values are
    comparable with other software; differences between nested models do not depend on it.
    """
    k, n, mu = (np.asarray(v, float) for v in (successes, trials, mu))
    return float(np.sum(gammaln(n + 1) - gammaln(k + 1) - gammaln(n - k + 1)
                        + k * np.log((mu + 1e-20) / (1 - mu + 1e-20)) + n * np.log(1 - mu + 1e-20)))


def fit_logit(X, successes, trials, *, max_iter: int = 100, tol: float = 1e-8) -> LogitFit:
    """Fit ``logit P(success) = X @ beta`` to grouped binomial data by IRLS.

    ``X`` is the design (one row per group, columns as given: add the intercept yourself),
    ``successes`` and ``trials`` the counts per group (trials > 0). Returns the estimate,
    the log-likelihood, whether the iteration converged, and whether it stopped at a
    perfect prediction (complete separation: then ``converged`` is False).

    The arithmetic is statsmodels' (the same formulas in the same order, its least-squares
    step and its final pseudo-inverse step), so the estimate is the same to the last bit or two.
    """
    X = np.asarray(X, float)
    n = np.asarray(trials, float)
    y = np.asarray(successes, float) / n
    mu = (y + 0.5) / 2.0
    p = _clip(mu)
    eta = np.log(p / (1.0 - p))
    dev_prev = _deviance(y, n, mu)
    if np.isnan(dev_prev):
        raise ValueError("the deviance of the starting values is NaN")
    converged, perfect, it = False, False, 0
    for it in range(1, max_iter + 1):
        p = _clip(mu)
        deriv = 1.0 / (p * (1.0 - p))          # d logit / d mu
        w = n * (1.0 / (deriv ** 2 * (p * (1.0 - p))))
        z = eta + deriv * (y - mu)             # the working response
        w_half = np.sqrt(w)
        wexog, wendog = w_half[:, None] * X, w_half * z
        beta = np.linalg.lstsq(wexog, wendog, rcond=-1)[0]
        eta = X @ beta
        mu = 1.0 / (1.0 + np.exp(-eta))
        if (np.abs(mu - y) <= 1e-8).all():  # np.allclose(mu - y, 0), without its overhead
            perfect = True
            break
        dev = _deviance(y, n, mu)
        if abs(dev - dev_prev) <= tol:
            converged = True
            break
        dev_prev = dev
    # the estimate of record is the last weighted least-squares step solved by pseudo-inverse
    beta = pinv_extended(wexog)[0] @ wendog
    mu = 1.0 / (1.0 + np.exp(-(X @ beta)))
    converged = converged and not perfect and bool(np.all(np.isfinite(beta)))
    return LogitFit(beta, loglik(y * n, n, mu), converged, perfect, it)


__all__ = ["LogitFit", "fit_logit", "loglik"]
