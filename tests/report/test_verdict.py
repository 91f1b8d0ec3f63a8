"""The verdict rows: the better side named only for findings, intervals at the claim's level, bounds, the contract."""
import math

import numpy as np
import pytest
from scipy import stats as st
from statsmodels.stats.multitest import multipletests

from sawbench.report import summary
from sawbench.report.metrics.registry import METRIC_IDS
from sawbench.report.verdict.rows import VERDICT_FIELDS, verdict_rows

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


def test_known_effects_are_findings_naming_the_better_side(known):
    rows = verdict_rows(known)
    tol = pick(rows, "push_impulse_tolerance", "+y")
    assert (tol["a"], tol["b"]) == ("clock (sim)", "single_contact (sim)")
    assert tol["claim"] == "finding" and tol["better"] == "single_contact (sim)"
    assert tol["effect"] == "ratio" and tol["unit"] == "N·s"
    assert tol["ci_low"] <= 40 / 60 <= tol["ci_high"] < 1
    assert tol["statement"].startswith("single_contact withstands ")
    assert "the sideways (+y) impulse of clock" in tol["statement"] and "Holm p" in tol["statement"]
    vel = pick(rows, "velocity_abs_error_m_s", "all")
    # |error| per walk: clock about 0.10 m/s, single_contact about 0.024 (the folded normal of sd 0.03)
    assert vel["claim"] == "finding" and vel["better"] == "single_contact (sim)"
    assert vel["statement"].startswith("single_contact tracks the commanded speed more closely than clock")
    cot = pick(rows, "cost_of_transport", "all")
    assert cot["claim"] == "finding" and cot["better"] == "single_contact (sim)" and cot["in_family"]
    # energy per metre is the same quantity as the cost of transport over m g: descriptive, never a finding
    en = pick(rows, "energy_j_per_m", "all")
    assert not en["in_family"] and en["claim"] in ("suggestive", "no_difference") and en["better"] is None
    err = pick(rows, "rotation_abs_error_deg", "1 s")
    assert err["claim"] == "no_difference" and err["better"] is None
    assert err["statement"].startswith("no detectable difference in |angular error| (1 s)")
    assert "could detect" in err["statement"]
    hw = pick(rows, "velocity_abs_error_m_s", "all", kind="sim_vs_hardware")
    assert (hw["a"], hw["b"]) == ("clock (hardware)", "clock (sim)") and hw["better"] is None


def test_rows_keep_the_contract(known):
    rows = verdict_rows(known)
    assert {r["metric"] for r in rows} <= set(METRIC_IDS)
    for r in rows:
        assert list(r)[: len(VERDICT_FIELDS)] == VERDICT_FIELDS
        assert r["effect"] in ("difference", "ratio") and isinstance(r["statement"], str)
        assert isinstance(r["n_a"], int) and isinstance(r["n_b"], int)
    assert summary.verdict_problems(summary.verdict_rows(rows)) == []


def test_holm_family_is_one_row_per_concept_and_matches_statsmodels(known):
    rows = verdict_rows(known)
    family = [r for r in rows if r["kind"] == "controllers" and r["in_family"]]
    # 2 directions + pooled success + 2 x (|error|, drift) + velocity + cost of transport; the median
    # |error| and energy per metre are descriptive
    assert len(family) == 9
    assert {r["metric"] for r in family} == {"push_impulse_tolerance", "push_success", "rotation_abs_error_deg",
                                             "rotation_drift_m", "velocity_abs_error_m_s", "cost_of_transport"}
    expected = multipletests([r["p_value"] for r in family], method="holm")[1]
    assert [r["p_value_holm"] for r in family] == pytest.approx(list(expected), rel=1e-12)
    outside = [r for r in rows if r["kind"] == "controllers" and not r["in_family"]]
    assert all(math.isnan(r["p_value_holm"]) and r["ci_level"] == pytest.approx(0.95) for r in outside)
    hw = [r for r in rows if r["kind"] == "sim_vs_hardware" and r["in_family"]]
    assert [r["p_value_holm"] for r in hw] == pytest.approx([r["p_value"] for r in hw])  # a family of one


def test_each_interval_agrees_with_its_claim():
    """At the level it is stated at, the interval excludes no difference exactly when the row is a finding."""
    checked = 0
    for seed in range(6):
        rng = np.random.default_rng(100 + seed)
        rec = campaign(push_records(rng, {"a": 40 + 4 * seed, "b": 46}, directions=("+y",)),
                       walk_records(rng, {"a": 1.0, "b": 1.0 + 0.02 * seed}, work_j_per_m={"a": 120, "b": 125}),
                       rotation_records(rng, {"a": (4.0, 0.05), "b": (4.0 + seed, 0.05)}))
        for r in verdict_rows(rec):
            if math.isnan(r["ci_low"]) or math.isnan(r["ci_high"]):
                continue
            null = 1.0 if r["effect"] == "ratio" else 0.0
            excludes = r["ci_low"] > null or r["ci_high"] < null
            if r["in_family"]:
                assert excludes == (r["claim"] == "finding"), r["statement"]
                assert excludes == (r["p_value_holm"] < 0.05), r["statement"]
            else:
                assert r["claim"] != "finding" and excludes == (r["p_value"] < 0.05), r["statement"]
            checked += 1
    assert checked > 50


def test_a_side_that_never_fell_has_a_bound_and_the_ratio_is_at_least():
    rng = np.random.default_rng(3)
    rec = campaign(push_records(rng, {"strong": 400, "weak": 45}, directions=("+x",)))
    tol = pick(verdict_rows(rec), "push_impulse_tolerance", "+x")
    strong_side = "a" if tol["a"].startswith("strong") else "b"
    assert tol[f"bound_{strong_side}"] == "more_than"
    # the largest impulse tested, 214 N x 500 ms: never a J50 beyond it
    assert tol[f"value_{strong_side}"] == pytest.approx(107.0)
    assert math.isnan(tol["estimate"])
    assert tol["effect_bound"] == ("at_least" if strong_side == "a" else "at_most")
    assert tol["claim"] == "finding" and tol["better"].startswith("strong")
    assert "at least" in tol["statement"] and "more than 107" in tol["statement"]
    assert "J50 1" not in tol["statement"].replace("J50 more than", "")  # no extrapolated point J50


def test_a_side_that_fell_at_every_push_is_bounded_below_and_the_report_runs(tmp_path):
    from sawbench.report import build_report_from_records

    rng = np.random.default_rng(4)
    rec = campaign(push_records(rng, {"fragile": 1.0, "steady": 55}, directions=("+x", "-y")))
    tol = pick(verdict_rows(rec), "push_impulse_tolerance", "+x")
    side = "a" if tol["a"].startswith("fragile") else "b"
    assert tol[f"bound_{side}"] == "less_than" and tol[f"value_{side}"] == pytest.approx(15.8)
    res = build_report_from_records(rec, tmp_path / "out", parallel=False)
    assert res.html.exists() and summary.verdict_problems(res.summary_doc["verdict"]) == []


def test_mann_whitney_mode_uses_hodges_lehmann_and_the_exact_test():
    rec = walk_records(np.random.default_rng(2), {"a": 1.00, "b": 1.10}, work_j_per_m={"a": 120, "b": 135})
    rows = verdict_rows(rec, continuous_test="mannwhitney")
    en = pick(rows, "energy_j_per_m")
    assert en["test"].startswith("Mann-Whitney") and "Hodges-Lehmann" in en["method"]
    # 5 against 5 without ties: scipy's exact test gives the same p-value
    x = rec[(rec["controller"] == "a")]
    y = rec[(rec["controller"] == "b")]
    jpm = lambda d: (d["positive_work_j"] / d["distance_m"]).to_numpy()  # noqa: E731
    assert en["p_value"] == pytest.approx(st.mannwhitneyu(jpm(x), jpm(y), method="exact").pvalue, rel=1e-12)
    with pytest.raises(ValueError, match="unknown continuous test"):
        verdict_rows(rec, continuous_test="ttest")


def test_constant_samples_cannot_tell_and_identical_outcomes_say_so():
    rec = rotation_records(np.random.default_rng(0), {"a": (1.0, 0.10), "b": (1.0, 0.11)}, durations=(1.0,),
                           trials=2, error_sd=0.5, drift_sd=0.0)
    r = pick(verdict_rows(rec), "rotation_drift_m", "1 s")
    assert r["estimate"] == pytest.approx(-0.01)
    assert math.isnan(r["p_value"]) and math.isnan(r["ci_low"]) and "constant" in r["reason"]
    assert r["claim"] == "cannot_tell" and r["better"] is None and r["statement"].startswith("cannot tell drift")
    one = rotation_records(np.random.default_rng(0), {"a": (1.0, 0.1), "b": (1.0, 0.1)}, durations=(1.0,), trials=1)
    r = pick(verdict_rows(one), "rotation_abs_error_deg", "1 s")
    assert r["claim"] == "cannot_tell" and "fewer than 2 trials a side (1 and 1)" in r["statement"]
    rng = np.random.default_rng(5)
    same = push_records(rng, {"a": 50}, directions=("+x",))
    twin = same.assign(controller="b", trial_id=same["trial_id"].str.replace("push-a-", "push-b-"))
    r = pick(verdict_rows(campaign(same, twin)), "push_impulse_tolerance", "+x")
    assert r["claim"] == "identical" and r["statement"].startswith("identical outcomes in forward (+x)")


def test_golden_sim_vs_hardware_velocity_by_hand():
    rows = verdict_rows(load_golden())
    r = pick(rows, "velocity_abs_error_m_s", kind="sim_vs_hardware")
    assert (r["a"], r["b"]) == ("a (hardware)", "a (sim)")
    # hardware 1.12, 1.14 m/s -> |errors| 0.12, 0.14; sim 0.96, 0.98 -> 0.04, 0.02. Difference of
    # means 0.13 - 0.03 = 0.10; each variance 2e-4, n = 2: se = sqrt(1e-4 + 1e-4), Welch df = 2.
    # The interval is stated at the row's Holm level: 1 - 0.05 p / p_holm.
    p = 2 * st.t.sf(0.10 / math.sqrt(2e-4), 2)
    assert r["p_value"] == pytest.approx(p)
    assert r["in_family"] and r["ci_level"] == pytest.approx(1 - 0.05 * p / r["p_value_holm"])
    half = st.t.ppf(0.5 + r["ci_level"] / 2, 2) * math.sqrt(2e-4)
    assert (r["value_a"], r["value_b"]) == pytest.approx((0.13, 0.03))
    assert r["estimate"] == pytest.approx(0.10)
    assert (r["ci_low"], r["ci_high"]) == pytest.approx((0.10 - half, 0.10 + half))
    assert r["claim"] == ("finding" if r["p_value_holm"] < 0.05 else "suggestive" if p < 0.05 else "no_difference")
