"""Firth's penalised logistic regression on grouped binomial data, free or under a linear constraint.

The push comparison model fits logit P(survive) = X @ beta to a few dozen groups of
trials (impulse, duration, side) many times: the full model, the model without the side
term (its penalised likelihood-ratio test), and the model with the J50 ratio held at each
value a profile-likelihood interval visits. Firth's penalised likelihood

    l*(beta) = sum_i [k_i log p_i + (n_i - k_i) log(1 - p_i)] + 1/2 log det(X' W X),  W = n p (1 - p)

has a finite maximum even when the trials are separated (a side that never fell), where
maximum likelihood has none, and its likelihood-ratio tests keep their level in samples
as small as a push campaign's (Heinze & Schemper 2002; checked here by
``benchmarks/calibrate_verdict.py``).

:func:`fit_firth` maximises l* over beta = T @ theta (T the identity for the free fit),
keeping the full model's penalty, as logistf and ``firthmodels`` do for their
restricted fits, by Newton-Raphson on theta with the modified score T' U*(beta),
U*_j = sum_i x_ij (k_i - n_i p_i + h_i (1/2 - p_i)), h the diagonal of the hat matrix,
and step halving on l*. ``firthmodels`` (``FirthLogisticRegression``) fits the free model
and tests single coefficients, but not a ratio of coefficients held fixed, which the
interval of a J50 ratio needs; ``tests/report/test_firth.py`` checks this fit against
``firthmodels`` to 1e-7 on the coefficients, the penalised log-likelihood and the
likelihood-ratio test.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Largest Newton step (in theta), as logistf limits it.
MAX_STEP = 5.0


@dataclass(frozen=True)
class FirthFit:
    """The penalised fit: ``theta`` (the free parameters), ``beta`` = T @ theta, l* and the covariance of beta."""

    theta: np.ndarray
    beta: np.ndarray
    loglik: float
    cov: np.ndarray
    converged: bool
    iterations: int


def _quantities(X: np.ndarray, k: np.ndarray, n: np.ndarray, beta: np.ndarray):
    eta = X @ beta
    p = 1.0 / (1.0 + np.exp(-eta))
    p = np.clip(p, 1e-15, 1.0 - 1e-15)
    w = n * p * (1.0 - p)
    info = (X * w[:, None]).T @ X
    sign, logdet = np.linalg.slogdet(info)
    if sign <= 0:
        raise np.linalg.LinAlgError("the information matrix is singular")
    # log-likelihood from the linear predictor (stable far into the tails)
    ll = float(np.sum(k * eta - n * np.logaddexp(0.0, eta)))
    return p, w, info, ll + 0.5 * logdet


def penalised_loglik(X, successes, trials, beta) -> float:
    """Firth's penalised log-likelihood l*(beta) of grouped binomial data (without the binomial coefficients)."""
    X = np.asarray(X, float)
    return _quantities(X, np.asarray(successes, float), np.asarray(trials, float), np.asarray(beta, float))[3]


def fit_firth(X, successes, trials, T=None, theta0=None, *, max_iter: int = 100, tol: float = 1e-9) -> FirthFit:
    """Maximise Firth's penalised likelihood over beta = T @ theta (see the module docstring).

    ``X``: design (groups x coefficients), ``successes`` and ``trials`` per group; ``T``
    (coefficients x free parameters, default the identity); ``theta0`` the start (default 0).
    Converged when the largest modified score and step are below ``tol``.
    Raises ``np.linalg.LinAlgError`` when the information is singular at the start.
    """
    X = np.asarray(X, float)
    k, n = np.asarray(successes, float), np.asarray(trials, float)
    T = np.eye(X.shape[1]) if T is None else np.asarray(T, float)
    theta = np.zeros(T.shape[1]) if theta0 is None else np.asarray(theta0, float).copy()
    p, w, info, lstar = _quantities(X, k, n, T @ theta)
    converged, it = False, 0
    for it in range(1, max_iter + 1):
        inv = np.linalg.inv(info)
        h = w * np.einsum("ij,jk,ik->i", X, inv, X)
        score = T.T @ (X.T @ (k - n * p + h * (0.5 - p)))
        info_t = T.T @ info @ T
        step = np.linalg.solve(info_t, score)
        big = np.max(np.abs(step))
        if big > MAX_STEP:
            step *= MAX_STEP / big
        if np.max(np.abs(score)) < tol and np.max(np.abs(step)) < tol:
            converged = True
            break
        t = 1.0
        while True:  # step halving keeps every iteration an ascent of l*
            cand = theta + t * step
            try:
                q = _quantities(X, k, n, T @ cand)
            except np.linalg.LinAlgError:
                q = None
            if q is not None and q[3] >= lstar - 1e-12:
                break
            t /= 2.0
            if t < 1e-10:
                q = None
                break
        if q is None:
            break
        theta = cand
        p, w, info, new = q
        if abs(new - lstar) < tol * 1e-3 and np.max(np.abs(t * step)) < tol:
            lstar = new
            converged = True
            break
        lstar = new
    beta = T @ theta
    cov = np.linalg.inv(info)
    return FirthFit(theta, beta, float(lstar), cov, converged, it)


def lr_pvalue(statistic: float) -> float:
    """P(chi-square with 1 df >= statistic)."""
    from scipy.special import chdtrc

    return float(chdtrc(1, max(0.0, statistic))) if math.isfinite(statistic) else math.nan


__all__ = ["FirthFit", "fit_firth", "lr_pvalue", "penalised_loglik"]
