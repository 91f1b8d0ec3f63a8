"""Comparison tables: the Holm family, sim-vs-hardware significance, the velocity call-out."""
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as st

from sawbench.report.verdict.compare import (
    DESCRIPTIVE_NOTE,
    compare_controllers,
    compare_sources,
    sim_vs_hardware,
    velocity_command_straddle,
)
from sawbench.report.stats.core import holm_adjust

from .synth import campaign, push_records, rotation_records


def test_per_condition_fisher_rows_are_descriptive_and_outside_the_family():
    rng = np.random.default_rng(0)
    rec = campaign(push_records(rng, {"a": 40, "b": 60}),
                   rotation_records(rng, {"a": (3.0, 0.05), "b": (3.0, 0.02)}, durations=(1.0,)))
    comp = compare_controllers(rec)
    per_cond = comp[comp["metric"] == "push_success"]
    assert len(per_cond) == 24  # 6 forces x 4 durations, one direction
    assert not per_cond["in_holm_family"].any() and per_cond["p_value_holm"].isna().all()
    assert (per_cond["note"].str.contains(DESCRIPTIVE_NOTE, regex=False)).all()
    # With stop-at-first-failure a condition has at most one failure: p >= 1/6 with 5 trials.
    assert per_cond["p_value"].min() >= 1 / 6 - 1e-12
    fam = comp[comp["in_holm_family"]]
    assert set(fam["metric"]) == {"push_success_pooled", "rotation_abs_angle_error_deg", "rotation_drift_m"}
    assert fam["p_value_holm"].to_numpy() == pytest.approx(holm_adjust(fam["p_value"].to_numpy()))
    # The drift test is adjusted over the 4 family tests only (pooled push overall and for +y,
    # |angular error|, drift), not over 28 with the per-condition Fisher tests.
    assert len(fam) == 4
    drift = fam[fam["metric"] == "rotation_drift_m"].iloc[0]
    padded = holm_adjust(comp["p_value"].to_numpy())[comp.index.get_loc(drift.name)]
    assert drift.p_value_holm <= padded


def _source_rows(p_values):
    n = len(p_values)
    return pd.DataFrame({
        "kind": "sim_vs_hardware", "metric": ["rotation_drift_m"] * n, "condition": [f"c{i}" for i in range(n)],
        "controller_a": "a", "source_a": "hardware", "controller_b": "a", "source_b": "sim",
        "n_a": 5, "n_b": 5, "value_a": 1.0, "value_b": 1.0, "difference": 0.0, "statistic_name": "t",
        "statistic": 1.0, "p_value": p_values, "p_value_holm": holm_adjust(p_values), "test": "Welch", "note": "",
        "in_holm_family": True})


def test_sim_vs_hardware_significant_uses_holm_not_raw_p():
    # Raw p 0.03 is below 0.05, but with two tests in the family Holm gives 0.06.
    t = sim_vs_hardware(_source_rows([0.03, 0.04]))
    assert list(t["p_value_holm"]) == pytest.approx([0.06, 0.06])
    assert not t["significant"].any() and not t["flagged"].any()
    t = sim_vs_hardware(_source_rows([0.001, 0.04]))
    assert list(t["significant"]) == [True, True]


def test_compare_sources_marks_the_family():
    rng = np.random.default_rng(1)
    rec = campaign(push_records(rng, {"a": 40}, source="hardware", forces=(100, 150), durations=(200,)),
                   push_records(rng, {"a": 45}, source="sim", forces=(100, 150), durations=(200,)))
    rows = compare_sources(rec)
    assert set(rows.loc[~rows["in_holm_family"], "metric"]) == {"push_success"}
    table = sim_vs_hardware(rows)
    assert not table.loc[table["metric"] == "push_success", "significant"].any()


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
