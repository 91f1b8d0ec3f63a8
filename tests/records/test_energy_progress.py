"""Every planned energy measurement is visibly taken or missing: the library count, `status` and `plan`.

The campaign: the paper's velocity walk (5 repeats) shared with the energy protocol, for
controllers a and b: 10 planned energy measurements (5 per controller), counted by hand below.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from paths import PROTOCOLS
from sawbench.campaign import plan_campaign
from sawbench.cli.main import app
from sawbench.records import record_trial
from sawbench.records.progress import energy_progress, missing_energy_measurements, walks_without_log


def _walk(i, controller="a"):
    return f"velocity-{controller}-1mps-0mps-10s-r{i}"


@pytest.fixture
def walks(tmp_path):
    c = plan_campaign([PROTOCOLS / "velocity.yaml", PROTOCOLS / "energy.yaml"], ["a", "b"], tmp_path / "c")
    t = np.linspace(0.0, 4.0, 4001)
    log = tmp_path / "motor.csv"
    pd.DataFrame({"time_s": t, "m.torque_nm": 2.0, "m.velocity_rad_s": 3.0}).to_csv(log, index=False)
    record_trial(c, _walk(1), {"distance_m": "9.6"}, log=log, window_s=(0.0, 4.0))  # a: measured
    for i in (2, 3, 4):
        record_trial(c, _walk(i), {"distance_m": "9.5"})                             # a: walked, no log
    record_trial(c, _walk(1, "b"), {"status": "aborted"})                            # b: not walked
    return c


def test_the_counts_by_hand(walks):
    table = energy_progress(walks.path)
    assert table.to_dict("records") == [
        {"controller": "a", "planned": 5, "measured": 1, "walked_without_log": 3, "to_walk": 1, "not_walked": 0},
        {"controller": "b", "planned": 5, "measured": 0, "walked_without_log": 0, "to_walk": 4, "not_walked": 1}]
    assert missing_energy_measurements(walks.path) == 9  # 10 planned, 1 taken
    from sawbench.records import load_records
    assert walks_without_log(load_records(walks.path)) == [_walk(2), _walk(3), _walk(4)]


def test_a_campaign_without_energy_has_nothing_missing(small_campaign):
    assert len(energy_progress(small_campaign.path)) == 0 and missing_energy_measurements(small_campaign.path) == 0


def test_status_lists_the_energy_measurement(walks):
    out = CliRunner().invoke(app, ["status", str(walks.path)], terminal_width=80).output
    lines = out.splitlines()
    assert "energy: 1 of 10 planned measurements taken, 9 missing" in lines
    assert "  a: 1 with a motor log, 3 walked without a log, 1 to walk" in lines
    assert "  b: 0 with a motor log, 0 walked without a log, 4 to walk, 1 aborted or invalid" in lines
    text = " ".join(out.split())
    assert f"without a log: {_walk(2)}, {_walk(3)}, {_walk(4)}; add one with" in text
    assert max(len(x) for x in lines) <= 80


def test_status_says_nothing_of_energy_where_none_is_planned(small_campaign):
    assert "energy" not in CliRunner().invoke(app, ["status", str(small_campaign.path)]).output


def test_plan_counts_the_energy_walks(tmp_path):
    out = CliRunner().invoke(app, ["plan", str(PROTOCOLS / "velocity.yaml"), str(PROTOCOLS / "energy.yaml"),
                                   "-c", "a", "-c", "b", "--out", str(tmp_path / "c")], terminal_width=80).output
    assert "  energy:   measured on 10 velocity walks, each from its motor log" in out.splitlines()
    plain = CliRunner().invoke(app, ["plan", str(PROTOCOLS / "velocity.yaml"), "-c", "a", "--out",
                                     str(tmp_path / "d")]).output
    assert "  energy:" not in plain
