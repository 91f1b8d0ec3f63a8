"""The grouped Firth fit against firthmodels, free and with a coefficient held at 0."""
import numpy as np
import pytest
from firthmodels import FirthLogisticRegression
from scipy import optimize, stats

from sawbench.report.stats.firth import fit_firth, lr_pvalue


def _data(seed, separated=False):
    rng = np.random.default_rng(seed)
    G = 24
    z = np.linspace(-2, 2, G // 2)
    X = np.column_stack([np.ones(G), np.tile(z, 2), np.repeat([0.0, 1.0], G // 2)])
    n = rng.integers(1, 6, G).astype(float)
    p = 1 / (1 + np.exp(-(0.3 - 1.8 * X[:, 1] - 0.7 * X[:, 2])))
    k = rng.binomial(n.astype(int), p).astype(float)
    if separated:
        k = np.where(X[:, 2] == 0, n, k)  # side a never fails: no maximum-likelihood estimate
    return X, k, n


def _rows(X, k, n):
    Xs, ys, ws = [], [], []
    for i in range(len(n)):
        if k[i]:
            Xs.append(X[i]), ys.append(1), ws.append(k[i])
        if n[i] - k[i]:
            Xs.append(X[i]), ys.append(0), ws.append(n[i] - k[i])
    return np.array(Xs), np.array(ys), np.array(ws)


@pytest.mark.parametrize("seed, separated", [(0, False), (1, False), (2, True), (3, True)])
def test_fit_and_likelihood_ratio_test_match_firthmodels(seed, separated):
    X, k, n = _data(seed, separated)
    fit = fit_firth(X, k, n)
    ref = FirthLogisticRegression(backend="numpy", fit_intercept=False, max_iter=200, gtol=1e-10, xtol=1e-10)
    ref.fit(*_rows(X, k, n)[:2], sample_weight=_rows(X, k, n)[2])
    assert fit.converged and np.max(np.abs(fit.beta - ref.coef_)) < 1e-7
    assert fit.loglik == pytest.approx(ref.loglik_, abs=1e-8)
    # the side term held at 0 with the full model's penalty, against scipy maximising l* directly
    held = fit_firth(X, k, n, np.delete(np.eye(3), 2, axis=1))

    def lstar(b):
        beta = np.array([b[0], b[1], 0.0])
        eta = X @ beta
        p = 1 / (1 + np.exp(-eta))
        info = (X * (n * p * (1 - p))[:, None]).T @ X
        return float(np.sum(k * eta - n * np.logaddexp(0, eta))) + 0.5 * np.linalg.slogdet(info)[1]

    res = optimize.minimize(lambda b: -lstar(b), np.zeros(2), method="BFGS", options={"gtol": 1e-10})
    assert held.loglik == pytest.approx(-res.fun, abs=1e-7)
    assert lr_pvalue(2 * (fit.loglik - held.loglik)) == pytest.approx(
        stats.chi2.sf(2 * (ref.loglik_ + res.fun), 1), rel=1e-5)
