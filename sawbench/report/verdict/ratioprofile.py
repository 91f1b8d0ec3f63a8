"""The profile penalised-likelihood interval of a J50 ratio (:mod:`sawbench.report.verdict.pushmodel`).

The push model is a Firth logistic regression of the outcome on log impulse with a common
slope and a side term; the J50 of a side is where its fitted success probability is one half,
so log(J50_a / J50_b) is a function of the side term over the slope. Holding that ratio at
``r`` is a linear constraint on the coefficients (``theta = T(r) @ phi``); the statistic is
twice the penalised log-likelihood lost under the constraint, and the interval at a level is
where it crosses the chi-square(1) quantile, found from the Wald guess outwards and then by
Brent's method. Imports only the statistics room (stats/firth.py).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize
from scipy import stats as _st

from sawbench.report.stats.firth import fit_firth

#: Ratios beyond this factor either way are taken as unbounded (the profile is flat out there).
RATIO_LIMIT = 1000.0


class RatioProfile:
    """The profile penalised likelihood of the J50 ratio of a fitted push model (``data``, design ``X``,
    penalised fit ``fit``, fitted ratio ``ratio``): the statistic at a ratio, and the interval at a level."""

    def __init__(self, data, X: np.ndarray, fit, ratio: float):
        self.data, self.X, self.fit, self.ratio = data, X, fit, ratio
        self._cache: dict[float, tuple[float, float]] = {}
        self._start = fit.theta[[0, 1] + list(range(3, X.shape[1]))]
        self._last = self._start

    def _T(self, r: float) -> np.ndarray:
        k = self.X.shape[1]
        T = np.zeros((k, k - 1))
        T[0, 0] = T[1, 1] = 1.0
        T[2, 1] = math.log(r) / self.data.sd
        for j in range(3, k):
            T[j, j - 1] = 1.0
        return T

    def statistic(self, log_r: float) -> float:
        """2 (l*_full - l*_constrained) with log J50_a / J50_b held at ``log_r``."""
        r = math.exp(log_r)
        try:
            # started from the last constrained fit: the bound search moves in small steps
            f = fit_firth(self.X, self.data.k, self.data.n, self._T(r), self._last)
        except np.linalg.LinAlgError:
            return math.inf
        if f.converged:
            self._last = f.theta
        return max(0.0, 2.0 * (self.fit.loglik - f.loglik))

    def interval(self, level: float) -> tuple[float, float]:
        key = round(level, 12)
        if key not in self._cache:
            q = float(_st.chi2.ppf(level, 1))
            centre = math.log(self.ratio)
            self._cache[key] = (math.exp(self._bound(centre, q, -1)), math.exp(self._bound(centre, q, 1)))
        return self._cache[key]

    def _bound(self, centre: float, q: float, way: int) -> float:
        """The end of the interval on one side: where the statistic reaches ``q`` (bracketed from the
        Wald guess outwards, then Brent's method)."""
        self._last = self._start
        f = lambda x: self.statistic(x) - q  # noqa: E731
        se = self.log_ratio_se()
        step = 1.1 * math.sqrt(q) * se if math.isfinite(se) and se > 0 else 0.05
        inner, limit = centre, math.log(RATIO_LIMIT)
        while True:
            outer = centre + way * step
            if abs(outer) > limit:
                return way * math.inf
            if f(outer) > 0:
                return optimize.brentq(f, min(inner, outer), max(inner, outer), xtol=1e-9)
            inner, step = outer, step * 1.6

    def log_ratio_se(self) -> float:
        """Standard error of log(J50_a / J50_b) from the penalised fit's covariance (delta method)."""
        _, b1, g = self.fit.beta[:3]
        sd = self.data.sd
        grad = np.zeros(len(self.fit.beta))
        grad[1] = -sd * g / b1**2
        grad[2] = sd / b1
        var = float(grad @ self.fit.cov @ grad)
        return math.sqrt(var) if var > 0 else math.nan


__all__ = ["RATIO_LIMIT", "RatioProfile"]
