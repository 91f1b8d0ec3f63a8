"""The push comparison model against direct (penalised) likelihood maximisation by scipy."""
import math

import numpy as np
import pandas as pd
import pytest
from scipy import optimize
from scipy import stats as st

from sawbench.report.metrics.frame import prepare
from sawbench.report.verdict.pushmodel import FIRTH, LR_TEST, ML, PENALISED_LR_TEST, compare_pair, push_model_comparisons
from sawbench.report.stats.core import z_value

from .synth import campaign, push_records

SCALE = 100.0  # the reference fits work on J / 100 N·s for conditioning


def trials(records):
    df = prepare(records, "push")
    df = df[(df["status"] == "done") & df["fell"].notna()]
    J = df["impulse_ns"].to_numpy(float) / SCALE
    side_b = (df["controller"] == "b").to_numpy(float)
    y = (~df["fell"].astype(bool)).to_numpy(float)
    return J, side_b, y


def loglik(beta, X, y):
    eta = X @ beta
    return float(np.sum(y * eta - np.logaddexp(0.0, eta)))


def info(beta, X):
    p = 1 / (1 + np.exp(-(X @ beta)))
    return (X * (p * (1 - p))[:, None]).T @ X


def penalised(beta, X, y):
    return loglik(beta, X, y) + 0.5 * np.linalg.slogdet(info(beta, X))[1]


def maximise(f, k, fixed=None):
    """Maximise f over k coefficients (``fixed``: index held at 0)."""
    free = [i for i in range(k) if i != fixed]

    def full(v):
        b = np.zeros(k)
        b[free] = v
        return b

    res = optimize.minimize(lambda v: -f(full(v)), np.zeros(len(free)), method="BFGS",
                            options={"gtol": 1e-9, "maxiter": 10000})
    res = optimize.minimize(lambda v: -f(full(v)), res.x, method="Nelder-Mead",
                            options={"xatol": 1e-10, "fatol": 1e-13, "maxiter": 40000})
    return full(res.x), -res.fun


def test_maximum_likelihood_fit_matches_direct_maximisation():
    rec = push_records(np.random.default_rng(1), {"a": 40, "b": 60})
    row = push_model_comparisons(rec).iloc[0]
    assert row.method == ML and row.test == LR_TEST and row.model == "impulse + side (common slope)" and not row.separation
    J, s, y = trials(rec)
    X = np.column_stack([np.ones_like(J), J, s])
    beta, ll = maximise(lambda b: loglik(b, X, y), 3)
    _, ll0 = maximise(lambda b: loglik(b, X, y), 3, fixed=2)
    c0, c1, c2 = beta
    j50a, j50b = -c0 / c1 * SCALE, -(c0 + c2) / c1 * SCALE
    assert row.j50_a == pytest.approx(j50a, rel=1e-5) and row.j50_b == pytest.approx(j50b, rel=1e-5)
    assert row.j90_a == pytest.approx((math.log(9) - c0) / c1 * SCALE, rel=1e-5)
    assert row.ratio == pytest.approx(j50a / j50b, rel=1e-5)
    assert row.lr_statistic == pytest.approx(2 * (ll - ll0), rel=1e-5)
    assert row.p_value == pytest.approx(st.chi2.sf(2 * (ll - ll0), 1), rel=1e-4)
    # Fieller bounds of J50_a solve (b0 + b1 J)^2 = z^2 Var(b0 + b1 J) with the inverse information.
    cov = np.linalg.inv(info(beta, X))
    z2 = z_value() ** 2
    for bound in (row.j50_a_low, row.j50_a_high):
        t = bound / SCALE
        assert (c0 + c1 * t) ** 2 == pytest.approx(z2 * (cov[0, 0] + 2 * t * cov[0, 1] + t * t * cov[1, 1]), rel=1e-4)
    # Delta method on log(J50_a / J50_b), gradient by central differences.
    def log_ratio(b):
        return math.log(b[0] / (b[0] + b[2]))
    h = 1e-6
    g = np.array([(log_ratio(beta + h * e) - log_ratio(beta - h * e)) / (2 * h) for e in np.eye(3)])
    se = math.sqrt(g @ cov @ g)
    assert (row.ratio_low, row.ratio_high) == pytest.approx(
        (j50a / j50b * math.exp(-z_value() * se), j50a / j50b * math.exp(z_value() * se)), rel=1e-4)


def threshold_campaign():
    """a survives every push up to 36 N·s and falls above; b up to 60 N·s: complete separation."""
    return push_records(np.random.default_rng(0), {"a": 38, "b": 62}, slope_per_ns=50.0)


def test_separation_is_detected_and_refitted_with_firth():
    rec = threshold_campaign()
    row = push_model_comparisons(rec).iloc[0]
    assert row.separation and row.method.startswith(FIRTH) and row.test == PENALISED_LR_TEST
    # Firth's estimate maximises l(b) + 1/2 log det I(b); its LR test holds the side term at 0
    # with the full model's penalty.
    J, s, y = trials(rec)
    X = np.column_stack([np.ones_like(J), J, s])
    beta, pl = maximise(lambda b: penalised(b, X, y), 3)
    _, pl0 = maximise(lambda b: penalised(b, X, y), 3, fixed=2)
    c0, c1, c2 = beta
    assert row.j50_a == pytest.approx(-c0 / c1 * SCALE, rel=1e-3)
    assert row.j50_b == pytest.approx(-(c0 + c2) / c1 * SCALE, rel=1e-3)
    assert row.lr_statistic == pytest.approx(2 * (pl - pl0), rel=1e-3)
    assert row.p_value < 1e-6 and np.isfinite(row.ratio_low) and row.ratio_high < 1


def test_duration_term_is_used_only_when_it_improves_the_fit():
    # Survival depends on duration at the same impulse: a strong effect, found by the LR test.
    rec = push_records(np.random.default_rng(3), {"a": 40, "b": 60}, duration_effect_per_ms=0.02)
    row = push_model_comparisons(rec).iloc[0]
    assert row.duration_term and row.model.startswith("impulse + side + duration") and row.duration_p < 0.05
    run = rec[rec["status"] == "done"]
    assert row.reference_duration_ms == pytest.approx(run["duration_ms"].mean())
    # One force only: duration is a linear function of impulse, so no duration term is tried.
    rec = push_records(np.random.default_rng(3), {"a": 40, "b": 60}, forces=(150,))
    row = push_model_comparisons(rec).iloc[0]
    assert not row.duration_term and math.isnan(row.duration_p)


def test_undefined_fits_say_why_and_give_the_bracket():
    rec = push_records(np.random.default_rng(0), {"a": 500, "b": 600}, slope_per_ns=5.0)
    row = push_model_comparisons(rec).iloc[0]
    assert math.isnan(row.p_value) and "no fall" in row.reason
    assert "did not fall at any tested impulse (15.8-107 N·s)" in row.reason_a
    df = prepare(push_records(np.random.default_rng(0), {"a": 40}), "push")
    one = compare_pair(df[df["status"] == "done"], "controller", "a", "b")
    assert "no push trials" in one["reason"] and one["n_b"] == 0


def test_a_side_that_never_fell_is_flagged_as_extrapolated():
    rec = push_records(np.random.default_rng(0), {"a": 38, "b": 500})
    row = push_model_comparisons(rec).iloc[0]
    assert row.successes_b == row.n_b
    assert "b did not fall at any tested impulse" in row.reason_b and "extrapolation" in row.reason_b
    assert row.ratio_high < 1 and row.p_value < 0.001


def test_sim_vs_hardware_pairs_sources_of_one_controller():
    rng = np.random.default_rng(4)
    rec = campaign(push_records(rng, {"a": 40}, source="hardware"), push_records(rng, {"a": 60}, source="sim"))
    rows = push_model_comparisons(rec)
    assert list(rows["kind"]) == ["sim_vs_hardware"]
    r = rows.iloc[0]
    assert (r.a, r.b, r.fixed) == ("hardware", "sim", "a")
    assert r.ratio_high < 1 and r.p_value < 0.01 and r.j50_a < r.j50_b


def test_survival_rising_with_impulse_gives_no_tolerance_but_keeps_the_test():
    rec = push_records(np.random.default_rng(2), {"a": 40, "b": 60}, slope_per_ns=-0.15)
    row = push_model_comparisons(rec).iloc[0]
    assert math.isnan(row.j50_a) and math.isnan(row.ratio)
    assert "does not fall with impulse" in row.reason_a and "tested impulses 15.8-107 N·s" in row.reason_a
    assert "ratio undefined" in row.reason and np.isfinite(row.p_value)
