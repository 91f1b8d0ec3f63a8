"""load_records: the records frame read from a real store (robot mass, booleans, log copies)."""
from __future__ import annotations

import math

import pandas as pd
import pytest

from sawbench.campaign import plan_campaign
from sawbench.report.metrics.checks import report_warnings
from sawbench.report.metrics.continuous import G, energy_efficiency
from sawbench.records import load_records
from sawbench.store import Store
from sawbench.trials.models import RECORD_TYPES

WALKS = """\
test: energy
name: energy
velocity_x_m_s: 1.0
duration_s: 10
trials: 2
"""
SIM_MASS = {1: 30.5, 2: 31.5}  # per repeat: each simulated trial ran on a randomised robot


@pytest.fixture
def mixed(tmp_path):
    """Controller a simulated (records carry the robot mass), controller b on hardware (no mass)."""
    proto = tmp_path / "energy.yaml"
    proto.write_text(WALKS)
    camp = plan_campaign([proto], ["a", "b"], tmp_path / "camp", seed=3)
    recs = []
    for t in camp.schedule:
        sim = t.controller == "a"
        recs.append(RECORD_TYPES[t.test].model_validate({
            "campaign_id": camp.campaign_id, "trial_id": t.trial_id, "test": t.test, "controller": t.controller,
            "source": "sim" if sim else "hardware", "protocol_hash": camp.protocol_hashes[t.protocol],
            "distance_m": 10.0, "positive_work_j": 1000.0, "work_definition": "positive_per_joint",
            "sim": {"robot_mass_kg": SIM_MASS[t.repeat], "seed": t.repeat} if sim else None}))
    with Store.open(camp.path) as store:
        store.append_many(recs)
    return camp


def _mass(df):
    return df.set_index(["controller", "repeat"])["robot_mass_kg"]


def test_simulated_records_keep_their_mass_when_a_mass_is_given(mixed):
    # Defect: --robot-mass-kg overwrote the mass every simulated record carries.
    m = _mass(load_records(mixed.path, robot_mass_kg=48.0))
    assert m[("a", 1)] == 30.5 and m[("a", 2)] == 31.5
    assert m[("b", 1)] == 48.0 and m[("b", 2)] == 48.0


def test_without_a_given_mass_hardware_walks_have_none_and_the_report_says_so(mixed):
    df = load_records(mixed.path)
    m = _mass(df)
    assert m[("a", 1)] == 30.5 and math.isnan(m[("b", 1)]) and math.isnan(m[("b", 2)])
    warn = report_warnings(df)
    assert (warn["category"] == "missing robot mass").sum() == 1
    # with the mass given, every walk has one: the warning goes, for the right reason
    warn = report_warnings(load_records(mixed.path, robot_mass_kg=48.0))
    assert not (warn["category"] == "missing robot mass").any()


def test_cost_of_transport_uses_each_trials_own_mass(mixed):
    en = energy_efficiency(load_records(mixed.path, robot_mass_kg=48.0)).set_index("controller")
    # W / (m g d) per trial, then the mean: a's two trials ran at 30.5 and 31.5 kg
    expect_a = (1000.0 / (30.5 * G * 10.0) + 1000.0 / (31.5 * G * 10.0)) / 2
    assert en.loc["a", "cost_of_transport_mean"] == pytest.approx(expect_a, rel=1e-12)
    assert en.loc["b", "cost_of_transport_mean"] == pytest.approx(1000.0 / (48.0 * G * 10.0), rel=1e-12)


def test_booleans_and_pending_trials(small_campaign):
    camp = small_campaign
    first, second = camp.schedule[0], camp.schedule[1]
    recs = [RECORD_TYPES["push"].model_validate({
        "campaign_id": camp.campaign_id, "trial_id": t.trial_id, "test": "push", "controller": t.controller,
        "protocol_hash": camp.protocol_hashes[t.protocol], "fell": fell})
        for t, fell in ((first, True), (second, False))]
    with Store.open(camp.path) as store:
        store.append_many(recs)
    df = load_records(camp.path).set_index("trial_id")
    assert df.loc[first.trial_id, "fell"] is True and df.loc[second.trial_id, "fell"] is False
    assert len(df) == len(camp.schedule)
    others = df.drop(index=[first.trial_id, second.trial_id])
    assert (others["status"] == "pending").all() and others["fell"].isna().all()
    assert df.loc[first.trial_id, "status"] == "done" and pd.isna(df.loc[first.trial_id, "log_file"])


def test_store_fields_refuse_a_path_that_is_not_a_field(small_campaign):
    with Store.open(small_campaign.path) as store:
        with pytest.raises(ValueError, match="not a record field path"):
            store.current_fields(["fell'); DROP TABLE records; --"])
        assert store.current_fields(["fell", "sim.robot_mass_kg"]) == []
