"""The grouped logistic IRLS of the push model against statsmodels' binomial GLM, fit by fit."""
import math
import warnings

import numpy as np
import pytest
import statsmodels.api as sm
from scipy import optimize
from statsmodels.tools.sm_exceptions import ConvergenceWarning, PerfectSeparationWarning

from sawbench.report.stats.glm import fit_logit, loglik


def _statsmodels(X, k, n):
    """statsmodels' fit as the push model used it: None when it signals separation or does not converge."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rank-deficient designs of the random draws: both use the pseudo-inverse
        warnings.simplefilter("error", PerfectSeparationWarning)
        warnings.simplefilter("error", ConvergenceWarning)
        try:
            res = sm.GLM(np.column_stack([k, n - k]), X, family=sm.families.Binomial()).fit(maxiter=100)
        except (PerfectSeparationWarning, ConvergenceWarning):
            return None
    return res if res.converged else None


def _designs(seed: int, count: int):
    """Random grouped designs like the push model's: intercept, impulse, side, duration, interaction."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        m = int(rng.integers(4, 50))
        z = rng.normal(size=m)
        side = rng.integers(0, 2, size=m).astype(float)
        cols = [np.ones(m), z, side, rng.normal(size=m), z * side][: int(rng.integers(2, 6))]
        X = np.column_stack(cols)
        n = rng.integers(1, 100, size=m).astype(float)
        beta = rng.normal(scale=1.5, size=X.shape[1])
        k = rng.binomial(n.astype(int), 1 / (1 + np.exp(-X @ beta))).astype(float)
        yield X, k, n


def test_irls_matches_statsmodels_to_1e8_on_400_random_fits():
    compared = 0
    for X, k, n in _designs(seed=12, count=400):
        ref = _statsmodels(X, k, n)
        fit = fit_logit(X, k, n)
        assert fit.converged == (ref is not None)
        if ref is None:
            continue
        compared += 1
        scale = np.maximum(1.0, np.abs(ref.params))
        assert np.all(np.abs(fit.params - ref.params) <= 1e-8 * scale)
        assert fit.loglik == pytest.approx(ref.llf, rel=1e-10, abs=1e-8)
    assert compared > 300


def test_the_estimate_maximises_the_likelihood_found_by_a_general_optimiser():
    # a second method: scipy's BFGS on the negative log-likelihood, from zero
    X, k, n = next(_designs(seed=3, count=1))
    fit = fit_logit(X, k, n)

    def nll(b):
        eta = X @ b
        return -float(np.sum(k * eta - n * np.logaddexp(0.0, eta)))

    opt = optimize.minimize(nll, np.zeros(X.shape[1]), method="BFGS", options={"gtol": 1e-10})
    assert fit.converged
    assert np.allclose(fit.params, opt.x, atol=1e-5)
    # the log-likelihood adds the binomial coefficients to the kernel
    const = float(np.sum([math.lgamma(a + 1) - math.lgamma(b + 1) - math.lgamma(a - b + 1) for a, b in zip(n, k)]))
    assert fit.loglik == pytest.approx(-opt.fun + const, abs=1e-7)


def test_complete_separation_is_reported_not_converged():
    # every group below 30 N·s survives, every group above falls: no finite estimate
    J = np.array([10.0, 20.0, 40.0, 50.0])
    X = np.column_stack([np.ones(4), (J - 30) / 10])
    fit = fit_logit(X, [5, 5, 0, 0], [5, 5, 5, 5])
    assert not fit.converged
    assert _statsmodels(X, np.array([5.0, 5, 0, 0]), np.array([5.0, 5, 5, 5])) is None


def test_loglik_by_hand():
    # two groups: 3 of 4 at p = 0.5, 1 of 2 at p = 0.25
    want = math.log(math.comb(4, 3) * 0.5 ** 4) + math.log(math.comb(2, 1) * 0.25 * 0.75)
    assert loglik([3, 1], [4, 2], [0.5, 0.25]) == pytest.approx(want, abs=1e-12)
