import math

import numpy as np
import pandas as pd
import pytest
from scipy import optimize

from sawbench.report.stats.core import z_value
from sawbench.report.metrics.tolerance import impulse_tolerance, tolerance_from_levels
from sawbench.report.stats.logistic import fieller_interval, fit_logistic


def levels(x, n, k):
    return pd.DataFrame({"impulse_ns": x, "trials": n, "successes": k})


def test_fit_matches_direct_likelihood_maximisation():
    x, n, k = np.array([20.0, 40, 60, 80, 100]), np.array([5, 5, 5, 5, 5]), np.array([5, 4, 3, 1, 1])

    def nll(b):
        eta = b[0] + b[1] * x
        return -np.sum(k * eta - n * np.logaddexp(0, eta))

    ref = optimize.minimize(nll, [0.0, 0.0], method="Nelder-Mead",
                            options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 20000}).x
    b0, b1, cov = fit_logistic(x, n, k)
    assert (b0, b1) == pytest.approx(tuple(ref), rel=1e-5)
    # The covariance is the inverse of the observed information at the optimum.
    p = 1 / (1 + np.exp(-(b0 + b1 * x)))
    X = np.column_stack([np.ones_like(x), x])
    info = (X * (n * p * (1 - p))[:, None]).T @ X
    assert cov == pytest.approx(np.linalg.inv(info), rel=1e-6)
    row = tolerance_from_levels(levels(x, n, k))
    assert row["status"] == "ok"
    assert row["impulse_ns_50"] == pytest.approx(-ref[0] / ref[1], rel=1e-5)
    assert row["impulse_ns_90"] == pytest.approx((math.log(9) - ref[0]) / ref[1], rel=1e-5)
    assert row["ci_low"] < row["impulse_ns_50"] < row["ci_high"]


def test_fieller_bounds_solve_the_defining_equation():
    b0, b1, cov = fit_logistic([20.0, 40, 60, 80, 100], [5] * 5, [5, 4, 3, 1, 1])
    z2 = z_value() ** 2
    for p in (0.5, 0.9):
        lo, hi = fieller_interval(p, b0, b1, cov)
        L = math.log(p / (1 - p))
        for theta in (lo, hi):
            lhs = (b0 + b1 * theta - L) ** 2
            rhs = z2 * (cov[0][0] + 2 * theta * cov[0][1] + theta**2 * cov[1][1])
            assert lhs == pytest.approx(rhs, rel=1e-9)


@pytest.mark.parametrize("k,status", [
    ([5, 5, 5], "no_failures"),
    ([0, 0, 0], "no_successes"),
    ([5, 5, 0], "separated"),       # complete separation between 40 and 60
    ([5, 3, 0], "separated"),       # quasi-complete: the mixed level is the only overlap
    ([0, 2, 5], "slope_not_negative"),
])
def test_unsupported_fits_say_so(k, status):
    row = tolerance_from_levels(levels([20.0, 40.0, 60.0], [5, 5, 5], k))
    assert row["status"] == status
    assert math.isnan(row["impulse_ns_50"]) and math.isnan(row["ci_low"])


def test_separation_gives_bracketing_impulses():
    row = tolerance_from_levels(levels([20.0, 40.0, 60.0], [5, 5, 5], [5, 5, 0]))
    assert (row["bracket_low_ns"], row["bracket_high_ns"]) == (40.0, 60.0)


def test_too_few_levels():
    row = tolerance_from_levels(levels([20.0, 40.0], [5, 5], [4, 1]))
    assert row["status"] == "too_few_levels"


def test_a_j50_beyond_the_tested_impulses_is_a_bound_not_a_number():
    # Success still high at the largest impulse: the 50 % point lies beyond the tested range.
    lv = levels([10.0, 20.0, 30.0], [10, 10, 10], [10, 9, 8])
    b0, b1, _ = fit_logistic(lv.impulse_ns, lv.trials, lv.successes)
    assert -b0 / b1 > 30  # what the fit alone says
    row = tolerance_from_levels(lv)
    assert row["status"] == "above_tested_range" and row["extrapolated_50"]
    assert math.isnan(row["impulse_ns_50"]) and row["bracket_low_ns"] == 30.0
    assert "lies above the tested impulses (10-30 N·s)" in row["note"]


def test_impulse_tolerance_pools_durations_and_splits_them():
    rows = []
    for f, t, fell in [(100, 200, [0, 0, 0]), (150, 200, [0, 0, 1]), (100, 400, [0, 1, 1]), (150, 400, [1, 1, 1]),
                       (200, 200, [0, 1, 1])]:
        for i, x in enumerate(fell):
            rows.append(dict(campaign_id="c", trial_id=f"{f}-{t}-{i}", test="push", controller="a", source="sim",
                             status="done", direction="+y", force_n=f, duration_ms=t, fell=bool(x)))
    tol = impulse_tolerance(pd.DataFrame(rows))
    pooled = tol[tol.duration_ms.isna()].iloc[0]
    assert pooled.levels == 4 and pooled.trials == 15  # impulses 20, 30, 40 (x2: 200x200 and 100x400), 60
    assert set(tol.duration_ms.dropna()) == {200.0, 400.0}


def test_negative_j50_is_not_an_estimate():
    # Success 8/20, 7/20, 6/20: below 50 % everywhere and falling slowly; the fitted J50 is
    # below zero impulse (the straight logistic extrapolated), which is no impulse at all.
    lv = levels([10.0, 20.0, 30.0], [20] * 3, [8, 7, 6])
    b0, b1, _ = fit_logistic(lv.impulse_ns, lv.trials, lv.successes)
    assert -b0 / b1 < 0  # what the fit alone says
    row = tolerance_from_levels(lv)
    assert row["status"] == "below_tested_range"
    assert math.isnan(row["impulse_ns_50"]) and math.isnan(row["ci_low"]) and math.isnan(row["impulse_ns_90"])
    assert row["bracket_high_ns"] == 10.0 and "below zero" in row["note"]


def test_negative_j90_is_dropped_and_j50_kept():
    lv = levels([10.0, 20.0, 30.0], [20] * 3, [11, 9, 6])
    b0, b1, _ = fit_logistic(lv.impulse_ns, lv.trials, lv.successes)
    assert (math.log(9) - b0) / b1 < 0 < -b0 / b1
    row = tolerance_from_levels(lv)
    assert row["status"] == "ok" and row["impulse_ns_50"] == pytest.approx(-b0 / b1)
    assert math.isnan(row["impulse_ns_90"]) and "J90" in row["note"]


def test_negative_interval_bound_is_clipped_to_zero():
    lv = levels([10.0, 20.0, 40.0, 60.0, 80.0], [10] * 5, [10, 9, 7, 6, 2])
    b0, b1, cov = fit_logistic(lv.impulse_ns, lv.trials, lv.successes)
    raw_lo, raw_hi = fieller_interval(0.9, b0, b1, cov)
    assert raw_lo < 0 < raw_hi  # the unclipped Fieller set reaches below zero impulse
    row = tolerance_from_levels(lv)
    assert row["ci90_low"] == 0.0 and row["ci90_high"] == pytest.approx(raw_hi)
    assert row["ci_low"] > 0 and "clipped" in row["note"]
