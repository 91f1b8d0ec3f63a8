"""The verdict rows: direction, intervals that cover known effects, statements, the contract."""
import math

import numpy as np
import pytest
from scipy import stats as st

from sawbench.report import summary
from sawbench.report.stats.core import holm_adjust
from sawbench.report.verdict.rows import METRICS, VERDICT_FIELDS, verdict_rows

from .conftest import load_golden
from .synth import campaign, push_records, rotation_records, walk_records


def pick(rows, metric, group=None, kind="controllers"):
    sel = [r for r in rows if r["metric"] == metric and r["kind"] == kind and (group is None or r["group"] == group)]
    assert len(sel) == 1, (metric, group, kind, [(r["metric"], r["group"], r["kind"]) for r in rows])
    return sel[0]


@pytest.fixture(scope="module")
def known():
    """single_contact: J50 60 N·s, 1.00 m/s, 120 J/m; clock: J50 40 N·s, 1.10 m/s, 135 J/m."""
    rng = np.random.default_rng(7)
    return campaign(
        push_records(rng, {"clock": 40, "single_contact": 60}, directions=("+y", "-x")),
        walk_records(rng, {"clock": 1.10, "single_contact": 1.00}, work_j_per_m={"clock": 135, "single_contact": 120}),
        rotation_records(rng, {"clock": (4.0, 0.06), "single_contact": (4.0, 0.02)}),
        walk_records(rng, {"clock": 1.10}, source="hardware"),
    )


def test_known_effects_name_the_better_side(known):
    rows = verdict_rows(known)
    tol = pick(rows, "push_impulse_tolerance", "+y")
    assert (tol["a"], tol["b"]) == ("clock (sim)", "single_contact (sim)")
    assert tol["better"] == "single_contact (sim)" and tol["effect"] == "ratio" and tol["unit"] == "N·s"
    assert tol["ci_low"] <= 40 / 60 <= tol["ci_high"] < 1
    assert tol["statement"].startswith("single_contact withstands ")
    assert "the sideways (+y) impulse of clock" in tol["statement"] and "likelihood-ratio p" in tol["statement"]
    vel = pick(rows, "velocity_m_s", "all")
    # e = distance from the 1 m/s command: clock 0.10, single_contact 0.00 -> e_a - e_b = 0.10.
    assert vel["better"] == "single_contact (sim)" and vel["ci_low"] <= 0.10 <= vel["ci_high"]
    assert vel["statement"].startswith("single_contact walks closer to the 1 m/s command than clock")
    en = pick(rows, "energy_j_per_m", "all")
    assert en["better"] == "single_contact (sim)" and en["ci_low"] <= 15 <= en["ci_high"]
    assert "single_contact has lower energy per metre than clock" in en["statement"]
    drift = pick(rows, "rotation_drift_m", "5 s")
    assert drift["better"] == "single_contact (sim)" and drift["unit"] == "m"
    err = pick(rows, "rotation_abs_error_deg", "1 s")
    assert err["ci_low"] <= 0 <= err["ci_high"] and err["better"] is None
    assert err["statement"].startswith("no detectable difference in |angular error| (1 s)")
    succ = pick(rows, "push_success", "all")
    assert succ["better"] == "single_contact (sim)" and succ["test"].startswith("Fisher")
    hw = pick(rows, "velocity_m_s", "all", kind="sim_vs_hardware")
    assert (hw["a"], hw["b"]) == ("clock (hardware)", "clock (sim)") and hw["better"] is None


def test_rows_keep_the_contract(known):
    rows = verdict_rows(known)
    assert {r["metric"] for r in rows} == set(METRICS)
    for r in rows:
        assert list(r)[: len(VERDICT_FIELDS)] == VERDICT_FIELDS
        assert r["effect"] in ("difference", "ratio") and isinstance(r["statement"], str)
    assert summary.verdict_problems(summary.verdict_rows(rows)) == []


def test_holm_family_is_the_verdict_rows_of_one_kind(known):
    rows = verdict_rows(known)
    ctrl = [r for r in rows if r["kind"] == "controllers"]
    # 2 directions + pooled success + 2 x 2 rotation + velocity + energy + CoT = 10 headline tests.
    assert len(ctrl) == 10
    assert [r["p_value_holm"] for r in ctrl] == pytest.approx(list(holm_adjust([r["p_value"] for r in ctrl])))
    hw = [r for r in rows if r["kind"] == "sim_vs_hardware"]
    assert [r["p_value_holm"] for r in hw] == pytest.approx([r["p_value"] for r in hw])  # a family of one


def replications(build, n, seed0=0):
    """n independent replications in one records table: replication i is source "r{i}"."""
    return campaign(*[build(np.random.default_rng(seed0 + i), f"r{i}") for i in range(n)])


def test_velocity_interval_coverage_and_no_effect_over_seeded_replications():
    rec = replications(lambda rng, src: walk_records(rng, {"a": 1.00, "b": 1.10}, source=src), 200)
    rows = [r for r in verdict_rows(rec) if r["metric"] == "velocity_m_s"]
    assert len(rows) == 200
    hits = sum(r["ci_low"] <= -0.10 <= r["ci_high"] for r in rows)
    assert 0.91 <= hits / 200 <= 0.99  # binomial sd of the coverage estimate: 0.015
    assert sum(r["better"] == r["a"] for r in rows) >= 195
    rec = replications(lambda rng, src: walk_records(rng, {"a": 0.95, "b": 0.95}, source=src), 100, 1000)
    rows = [r for r in verdict_rows(rec) if r["metric"] == "velocity_m_s"]
    assert sum(r["better"] is None for r in rows) >= 90


def test_push_ratio_coverage_and_no_effect_over_seeded_replications():
    n = 60
    rec = replications(lambda rng, src: push_records(rng, {"a": 40, "b": 60}, source=src), n)
    rows = [r for r in verdict_rows(rec) if r["metric"] == "push_impulse_tolerance"]
    assert len(rows) == n
    hits = sum(r["ci_low"] <= 40 / 60 <= r["ci_high"] for r in rows)
    assert hits / n >= 0.85  # coverage sd with 60 replications: 0.028
    assert sum(r["better"] == r["b"] for r in rows) >= 57
    rec = replications(lambda rng, src: push_records(rng, {"a": 50, "b": 50}, source=src), 30, 500)
    rows = [r for r in verdict_rows(rec) if r["metric"] == "push_impulse_tolerance"]
    assert sum(r["better"] is None for r in rows) >= 25


def test_separated_push_data_give_a_firth_row_not_an_error():
    rec = push_records(np.random.default_rng(0), {"a": 38, "b": 62}, slope_per_ns=50.0)
    r = pick(verdict_rows(rec), "push_impulse_tolerance", "+y")
    assert "Firth" in r["method"] and "penalised" in r["test"]
    assert r["better"] == "b (sim)" and math.isfinite(r["p_value"])


def test_mann_whitney_mode_uses_hodges_lehmann():
    rec = walk_records(np.random.default_rng(2), {"a": 1.00, "b": 1.10}, work_j_per_m={"a": 120, "b": 135})
    rows = verdict_rows(rec, continuous_test="mannwhitney")
    en = pick(rows, "energy_j_per_m")
    assert en["test"].startswith("Mann-Whitney") and "Hodges-Lehmann" in en["method"]
    assert "Mann-Whitney p" in en["statement"]
    with pytest.raises(ValueError, match="unknown continuous test"):
        verdict_rows(rec, continuous_test="ttest")


def test_constant_samples_give_no_p_value_with_a_reason():
    rec = rotation_records(np.random.default_rng(0), {"a": (1.0, 0.10), "b": (1.0, 0.11)}, durations=(1.0,),
                           trials=2, error_sd=0.5, drift_sd=0.0)
    r = pick(verdict_rows(rec), "rotation_drift_m", "1 s")
    assert r["estimate"] == pytest.approx(-0.01)
    assert math.isnan(r["p_value"]) and math.isnan(r["ci_low"]) and "constant" in r["reason"]
    assert r["better"] is None


def test_golden_sim_vs_hardware_velocity_by_hand():
    rows = verdict_rows(load_golden())
    r = pick(rows, "velocity_m_s", kind="sim_vs_hardware")
    assert (r["a"], r["b"]) == ("a (hardware)", "a (sim)")
    # hardware 1.12, 1.14 -> distances from the command 0.12, 0.14 (above it); sim 0.96, 0.98 ->
    # 0.04, 0.02 (below it). Difference 0.13 - 0.03 = 0.10; each variance 2e-4, n = 2:
    # se = sqrt(1e-4 + 1e-4), Welch df = (2e-4)^2 / (2 (1e-4)^2) = 2.
    half = st.t.ppf(0.975, 2) * math.sqrt(2e-4)
    assert (r["value_a"], r["value_b"]) == pytest.approx((1.13, 0.97))
    assert r["estimate"] == pytest.approx(0.10)
    assert (r["ci_low"], r["ci_high"]) == pytest.approx((0.10 - half, 0.10 + half))
    assert r["better"] == "a (sim)"
    rot = pick(rows, "rotation_abs_error_deg", "1 s")
    # |errors| a: 2, 4, 3 (var 1); b: 1, 1, 2 (var 1/3): difference 5/3, se 2/3, df 3.2.
    half = st.t.ppf(0.975, 3.2) * 2 / 3
    assert rot["estimate"] == pytest.approx(5 / 3)
    assert (rot["ci_low"], rot["ci_high"]) == pytest.approx((5 / 3 - half, 5 / 3 + half))
