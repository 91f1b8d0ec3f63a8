"""The golden campaign's metrics against values computed by hand from its records."""
import math

import numpy as np
import pytest
from scipy import stats

from sawbench.report import (
    compute_metrics,
    energy_efficiency,
    push_success,
    rotation_accuracy,
    velocity_accuracy,
)

Z = 1.959963984540054  # two-sided 95 % standard-normal quantile


def wilson_by_hand(k, n):
    p = k / n
    centre = (p + Z**2 / (2 * n)) / (1 + Z**2 / n)
    half = Z / (1 + Z**2 / n) * math.sqrt(p * (1 - p) / n + Z**2 / (4 * n**2))
    return centre - half, centre + half


def row(df, **where):
    sel = df
    for k, v in where.items():
        sel = sel[sel[k] == v]
    assert len(sel) == 1, where
    return sel.iloc[0]


# (controller, direction, force, duration) -> (trials, successes, not_run, pending, excluded)
PUSH_EXPECTED = {
    ("a", "+x", 100, 200): (5, 5, 0, 0, 0),
    ("a", "+x", 150, 200): (3, 2, 2, 0, 0),
    ("a", "+x", 100, 400): (2, 1, 3, 0, 0),
    ("a", "+x", 150, 400): (1, 0, 4, 0, 0),
    ("a", "-x", 100, 200): (4, 4, 0, 1, 0),
    ("b", "+x", 100, 200): (5, 4, 0, 0, 0),
    ("b", "+x", 150, 200): (2, 2, 0, 0, 1),
}


def test_push_counts_rates_and_wilson_match_hand_computation(golden):
    push = push_success(golden)
    assert len(push) == len(PUSH_EXPECTED)
    for (ctrl, d, f, t), (n, k, not_run, pending, excluded) in PUSH_EXPECTED.items():
        r = row(push, controller=ctrl, direction=d, force_n=f, duration_ms=t)
        assert (r.trials, r.successes, r.not_run, r.pending, r.excluded) == (n, k, not_run, pending, excluded)
        assert r.success_rate == pytest.approx(k / n, abs=1e-15)
        assert r.impulse_ns == pytest.approx(f * t / 1000)
        lo, hi = wilson_by_hand(k, n)
        assert (r.ci_low, r.ci_high) == pytest.approx((lo, hi), abs=1e-12)
        ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert (r.ci_low, r.ci_high) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_stop_rule_trials_are_excluded_not_failures(golden):
    r = row(push_success(golden), controller="a", direction="+x", force_n=150, duration_ms=400)
    # 1 run trial that fell, 4 skipped by the stop rule: 0/1, not 0/5 and not 1/5.
    assert (r.trials, r.successes, r.not_run, r.planned) == (1, 0, 4, 5)


def test_rotation_matches_hand_computation(golden):
    rot = rotation_accuracy(golden)
    r = row(rot, controller="a", duration_s=1)
    assert r.trials == 3
    assert r.angle_error_deg_mean_abs == pytest.approx((2 + 4 + 3) / 3)
    assert r.angle_error_deg_std == pytest.approx(1.0)  # |errors| 2, 4, 3: sample std 1
    assert r.angle_error_deg_bias == pytest.approx((2 - 4 + 3) / 3)
    assert r.drift_m_mean == pytest.approx(0.05)
    assert r.drift_m_std == pytest.approx(0.05)
    assert r.commanded_rotation_deg == pytest.approx(math.degrees(0.5))
    one = row(rot, controller="a", duration_s=5)
    # The invalid trial (400 deg) is excluded; one trial left: std undefined, not 0.
    assert one.trials == 1 and one.excluded == 1
    assert one.angle_error_deg_mean_abs == 10 and math.isnan(one.angle_error_deg_std)
    assert math.isnan(one.drift_m_std)
    b = row(rot, controller="b", duration_s=1)
    assert b.angle_error_deg_mean_abs == pytest.approx(4 / 3)
    assert b.angle_error_deg_bias == pytest.approx(0.0)
    assert b.angle_error_deg_std == pytest.approx(math.sqrt(((1 - 4/3)**2 * 2 + (2 - 4/3)**2) / 2))


def test_velocity_matches_hand_computation(golden):
    vel = velocity_accuracy(golden)
    hw = row(vel, controller="a", source="hardware")
    assert hw.trials == 2 and hw.commanded_m_s == 1 and hw.duration_s == 10
    assert hw.distance_m_mean == pytest.approx(11.3)
    assert hw.distance_m_std == pytest.approx(math.sqrt(0.1**2 + 0.1**2))
    assert hw.velocity_m_s_mean == pytest.approx(1.13)
    assert hw.ratio_to_commanded == pytest.approx(1.13)
    sim = row(vel, controller="a", source="sim")
    assert sim.velocity_m_s_mean == pytest.approx(0.97)


def test_energy_matches_hand_computation(golden):
    en = energy_efficiency(golden)
    r = row(en, controller="a", source="hardware")
    per_m = [1500 / 11.2, 1600 / 11.4]
    assert r.trials == 2
    assert r.positive_work_j_mean == pytest.approx(1550)
    assert r.energy_j_per_m_mean == pytest.approx(sum(per_m) / 2)
    assert r.energy_j_per_m_std == pytest.approx(abs(per_m[0] - per_m[1]) / math.sqrt(2))
    cot = [1500 / (48 * 9.80665 * 11.2), 1600 / (48 * 9.80665 * 11.4)]
    assert r.cost_of_transport_mean == pytest.approx(sum(cot) / 2)


def test_sim_vs_hardware_flags_the_velocity_gap(golden):
    t = compute_metrics(golden)["sim_vs_hardware"]
    v = row(t, controller="a", metric="velocity_abs_error_m_s")
    # |velocity error| per walk: hardware 1.12, 1.14 m/s -> 0.12, 0.14; sim 0.96, 0.98 -> 0.04, 0.02
    assert (v.hardware, v.sim) == pytest.approx((0.13, 0.03))
    assert v.difference == pytest.approx(0.10)
    assert v.relative_difference == pytest.approx(0.10 / 0.13)
    assert v.p_value == pytest.approx(stats.ttest_ind([0.12, 0.14], [0.04, 0.02], equal_var=False).pvalue)
    assert bool(v.exceeds_threshold) and bool(v.flagged)


def test_controller_comparison_fisher_per_condition(golden):
    comp = compute_metrics(golden)["comparisons"]
    c = comp[(comp["kind"] == "controllers") & (comp["condition"] == "+x, 100 N, 200 ms")]
    assert len(c) == 1
    c = c.iloc[0]
    # a: 5/5, b: 4/5 -> table [[5, 0], [4, 1]]: hypergeometric two-sided p = 1.
    assert (c.controller_a, c.controller_b, c.n_a, c.n_b) == ("a", "b", 5, 5)
    assert c.p_value == pytest.approx(1.0)
    assert c.test.startswith("Fisher")
    pooled = comp[(comp["condition"] == "+x, pooled over the conditions both ran")
                  & (comp["kind"] == "controllers")].iloc[0]
    # Shared conditions: +x 100/200 and +x 150/200 -> a 7/8, b 6/7.
    assert (pooled.n_a, pooled.n_b) == (8, 7)
    assert pooled.p_value == pytest.approx(stats.fisher_exact([[7, 1], [6, 1]]).pvalue)


def test_tolerance_statuses_on_golden(golden):
    tol = compute_metrics(golden)["impulse_tolerance"]
    pooled = tol[(tol.controller == "a") & (tol.direction == "+x") & tol.duration_ms.isna()].iloc[0]
    assert pooled.status == "ok" and pooled.levels == 4
    per_dur = tol[(tol.controller == "a") & (tol.direction == "+x") & (tol.duration_ms == 200)].iloc[0]
    # 5/5 at 20 N*s and 2/3 at 30 N*s: only two impulse levels.
    assert per_dur.status == "too_few_levels" and np.isnan(per_dur.impulse_ns_50)
    no_fail = tol[(tol.controller == "a") & (tol.direction == "-x")].iloc[0]
    assert no_fail.status == "no_failures" and no_fail.bracket_low_ns == 20
