"""The push comparison model against direct penalised-likelihood maximisation by scipy (trial by trial)."""
import math

import numpy as np
import pytest
from scipy import optimize
from scipy import stats as st

from sawbench.report.metrics.frame import prepare
from sawbench.report.verdict.pushmodel import METHOD, TEST, compare_pair, push_model_comparisons

from .synth import campaign, push_records


def trials(records):
    """Each run trial as (log impulse, side b, survived): the model's covariates, ungrouped."""
    df = prepare(records, "push")
    df = df[(df["status"] == "done") & df["fell"].notna()]
    logJ = np.log(df["impulse_ns"].to_numpy(float))
    side_b = (df["controller"] == "b").to_numpy(float)
    y = (~df["fell"].astype(bool)).to_numpy(float)
    return logJ, side_b, y


def penalised(beta, X, y):
    """Firth's l*(beta) on ungrouped trials: l(beta) + 1/2 log det I(beta)."""
    eta = X @ beta
    p = 1 / (1 + np.exp(-eta))
    info = (X * (p * (1 - p))[:, None]).T @ X
    return float(np.sum(y * eta - np.logaddexp(0.0, eta))) + 0.5 * np.linalg.slogdet(info)[1]


def maximise(f, k, constraint=None):
    """Maximise f over beta (k coefficients); ``constraint``: a function of the free vector giving beta."""
    full = constraint or (lambda v: v)
    n = k if constraint is None else k - 1
    res = optimize.minimize(lambda v: -f(full(v)), np.zeros(n), method="BFGS", options={"gtol": 1e-10})
    res = optimize.minimize(lambda v: -f(full(v)), res.x, method="Nelder-Mead",
                            options={"xatol": 1e-11, "fatol": 1e-14, "maxiter": 40000})
    return full(res.x), -res.fun


def _comparison(rec, direction="+y"):
    return next(c for kind, fixed, d, a, b, c in push_model_comparisons(rec) if d == direction)


def test_estimate_test_and_interval_match_direct_maximisation():
    rec = push_records(np.random.default_rng(1), {"a": 40, "b": 60})
    c = _comparison(rec)
    assert c.result.test == TEST and c.result.method == METHOD and c.model == "impulse + side (common slope)"
    x, s, y = trials(rec)
    X = np.column_stack([np.ones_like(x), x, s])
    f = lambda b: penalised(b, X, y)  # noqa: E731
    beta, pl = maximise(f, 3)
    c0, c1, c2 = beta
    ratio = math.exp(c2 / c1)  # log J50_a - log J50_b on the raw log scale
    assert c.result.estimate == pytest.approx(ratio, rel=1e-5)
    assert c.a.value == pytest.approx(math.exp(-c0 / c1), rel=1e-5)
    assert c.b.value == pytest.approx(math.exp(-(c0 + c2) / c1), rel=1e-5)
    _, pl0 = maximise(f, 3, lambda v: np.array([v[0], v[1], 0.0]))
    assert c.result.p_value == pytest.approx(st.chi2.sf(2 * (pl - pl0), 1), rel=1e-4)
    # the interval's ends are the ratios whose constrained fit sits chi2(level) below the full one
    lo, hi = c.result.interval(0.95)
    for r in (lo, hi):
        _, plr = maximise(f, 3, lambda v, r=r: np.array([v[0], v[1], v[1] * math.log(r)]))
        assert 2 * (pl - plr) == pytest.approx(st.chi2.ppf(0.95, 1), rel=1e-4)
    assert lo < 40 / 60 < hi < 1


def test_interval_excludes_one_exactly_when_the_test_rejects_at_every_level():
    rec = push_records(np.random.default_rng(6), {"a": 48, "b": 55}, directions=("+x",))
    res = _comparison(rec, "+x").result
    for level in (0.5, 0.8, 0.9, 0.95, 0.99, 0.999):
        lo, hi = res.interval(level)
        assert (lo > 1 or hi < 1) == (res.p_value < 1 - level)
    lo, hi = res.interval(1 - res.p_value)  # at the test's own p-value the interval touches 1
    assert min(abs(lo - 1), abs(hi - 1)) < 1e-6


def test_a_side_that_never_fell_gives_a_one_sided_bound_within_the_tested_range():
    rec = push_records(np.random.default_rng(0), {"a": 38, "b": 500})
    c = _comparison(rec)
    assert c.b.status == "no_failures" and c.b.bound == "more_than" and c.b.value == pytest.approx(107.0)
    assert c.effect_bound == "at_most" and math.isnan(c.result.estimate)
    lo, hi = c.result.interval(0.95)
    assert lo == 0.0 and hi < 1 and c.result.p_value < 0.001
    assert "b did not fall at any tested impulse (15.8-107 N·s)" in c.b.note


def test_separated_sides_are_bracketed_and_the_ratio_is_a_range():
    """a survives every push up to 36 N·s and falls above; b up to 60 N·s: each side separated."""
    rec = push_records(np.random.default_rng(0), {"a": 38, "b": 62}, slope_per_ns=50.0)
    c = _comparison(rec)
    assert c.a.bound == "between" and c.b.bound == "between"
    assert c.a.value <= 38 <= c.a.value_high and c.b.value <= 62 <= c.b.value_high
    assert c.effect_bound == "between" and math.isnan(c.result.estimate)
    lo, hi = c.result.interval(0.95)
    assert 0 < lo < hi < 1 and c.result.p_value < 1e-4


def test_duration_term_is_used_only_when_it_improves_the_fit():
    # Survival depends on duration at the same impulse: a strong effect, found by its test.
    rec = push_records(np.random.default_rng(3), {"a": 40, "b": 60}, duration_effect_per_ms=0.02)
    c = _comparison(rec)
    assert c.duration_term and c.model.startswith("impulse + side + duration")
    run = rec[rec["status"] == "done"]
    assert c.reference_duration_ms == pytest.approx(run["duration_ms"].mean())
    # One force only: duration is a function of impulse, so no duration term is tried.
    c = _comparison(push_records(np.random.default_rng(3), {"a": 40, "b": 60}, forces=(150,)))
    assert not c.duration_term


def test_comparisons_that_cannot_be_told_say_why():
    c = _comparison(push_records(np.random.default_rng(0), {"a": 500, "b": 600}, slope_per_ns=5.0))
    assert not c.result.testable and math.isnan(c.result.p_value) and "neither side fell" in c.reason
    assert c.a.bound == "more_than" and c.b.bound == "more_than"
    df = prepare(push_records(np.random.default_rng(0), {"a": 40}), "push")
    one = compare_pair(df[df["status"] == "done"], "controller", "a", "b")
    assert "no push trials" in one.reason and one.result.n_b == 0


def test_sim_vs_hardware_pairs_sources_of_one_controller():
    rng = np.random.default_rng(4)
    rec = campaign(push_records(rng, {"a": 40}, source="hardware"), push_records(rng, {"a": 60}, source="sim"))
    out = push_model_comparisons(rec)
    assert [o[:5] for o in out] == [("sim_vs_hardware", "a", "+y", "hardware", "sim")]
    res = out[0][5].result
    assert res.interval(0.95)[1] < 1 and res.p_value < 0.01


def test_survival_rising_with_impulse_gives_no_ratio_but_keeps_the_test():
    rec = push_records(np.random.default_rng(2), {"a": 40, "b": 60}, slope_per_ns=-0.15)
    c = _comparison(rec)
    assert math.isnan(c.result.estimate) and "does not fall with impulse" in c.reason
    assert np.isfinite(c.result.p_value)
