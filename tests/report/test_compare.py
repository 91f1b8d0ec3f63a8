"""The descriptive comparisons: push condition by condition, hardware against simulation, the velocity call-out."""
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as st

from sawbench.report.verdict.compare import (
    DESCRIPTIVE_NOTE,
    push_condition_comparisons,
    sim_vs_hardware,
    velocity_command_straddle,
)
from sawbench.report.verdict.rows import verdict_rows

from .synth import campaign, push_records, rotation_records


def test_per_condition_fisher_rows_match_scipy_and_say_they_are_descriptive_once():
    rng = np.random.default_rng(0)
    rec = campaign(push_records(rng, {"a": 40, "b": 60}),
                   rotation_records(rng, {"a": (3.0, 0.05), "b": (3.0, 0.02)}, durations=(1.0,)))
    comp = push_condition_comparisons(rec)
    per_cond = comp[~comp["condition"].str.contains("pooled")]
    assert len(per_cond) == 24  # 6 forces x 4 durations, one direction
    assert (comp["metric"] == "push_success").all() and set(comp["kind"]) == {"controllers"}
    assert "Holm" in DESCRIPTIVE_NOTE and not comp["note"].str.contains("Holm").any()  # said once, for the table
    # With stop-at-first-failure a condition has at most one failure: p >= 1/6 with 5 trials.
    assert per_cond["p_value"].min() >= 1 / 6 - 1e-12
    row = per_cond.iloc[5]
    ka, kb = round(row.value_a * row.n_a), round(row.value_b * row.n_b)
    expected = st.fisher_exact([[ka, row.n_a - ka], [kb, row.n_b - kb]]).pvalue
    assert row.p_value == pytest.approx(expected) and row.difference == pytest.approx(row.value_a - row.value_b)
    pooled = comp[comp["condition"] == "+y, pooled over the conditions both ran"].iloc[0]
    assert pooled.n_a == per_cond["n_a"].sum() and pooled.n_b == per_cond["n_b"].sum()


def test_sim_vs_hardware_rows_come_from_the_verdict_and_flag_findings_or_gaps():
    rng = np.random.default_rng(1)
    rec = campaign(rotation_records(rng, {"a": (3.0, 0.05)}, source="hardware", durations=(1.0,)),
                   rotation_records(rng, {"a": (3.0, 0.10)}, source="sim", durations=(1.0,)))
    rows = verdict_rows(rec)
    table = sim_vs_hardware(rows)
    drift = table[table["metric"] == "rotation_drift_m"].iloc[0]
    verdict = next(r for r in rows if r["metric"] == "rotation_drift_m" and r["kind"] == "sim_vs_hardware")
    assert (drift.hardware, drift.sim) == pytest.approx((verdict["value_a"], verdict["value_b"]))
    assert drift.relative_difference == pytest.approx((drift.hardware - drift.sim) / abs(drift.hardware))
    assert drift.significant == (verdict["claim"] == "finding")
    assert drift.flagged == (drift.significant or abs(drift.relative_difference) >= 0.10)
    assert sim_vs_hardware([]).empty


def _velocity_table(rows):
    return pd.DataFrame([dict(controller="a", commanded_m_s=1.0, duration_s=10.0, source=src,
                              velocity_m_s_mean=m, velocity_m_s_std=s, trials=n) for src, m, s, n in rows])


def test_straddle_needs_each_interval_to_exclude_the_command():
    # Hardware 1.015 m/s, n = 5, std chosen so its 95 % interval is 0.990-1.040: it contains the
    # command, so nothing overshoots (the mean-only rule called this out).
    sd = 0.025 * math.sqrt(5) / st.t.ppf(0.975, 4)
    t = _velocity_table([("hardware", 1.015, sd, 5), ("sim", 0.95, 0.01, 5)])
    assert velocity_command_straddle(t) == []
    t = _velocity_table([("hardware", 1.13, 0.01, 5), ("sim", 0.90, 0.01, 5)])
    msgs = velocity_command_straddle(t)
    assert len(msgs) == 1 and "hardware overshoots and simulation undershoots" in msgs[0]
    assert "1.12-1.14" in msgs[0]  # 1.13 +- t(0.975, 4) 0.01 / sqrt(5) = +-0.0124
    # One trial: no interval, so no claim.
    assert velocity_command_straddle(_velocity_table([("hardware", 1.13, float("nan"), 1),
                                                      ("sim", 0.90, 0.01, 5)])) == []
