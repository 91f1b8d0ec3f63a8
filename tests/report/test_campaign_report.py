"""End to end: a campaign planned and recorded with sawbench's own APIs, reported by the CLI."""
import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from sawbench.campaign import load_campaign, plan_campaign
from sawbench.records import record_trial
from sawbench.report import build_report
from sawbench.report.build import label_campaigns
from sawbench.report.metrics.checks import report_warnings

PUSH = """schema_version: 1
test: push
name: push
directions: ["+x"]
forces: [{force_n: 100}, {force_n: 150}]
durations_ms: [200]
trials_per_condition: 3
stop_rule: first_failure
order: ascending_impulse
rope_height_m: 1.22
max_impulse_ns: 130
settle_s: 3.0
recovery_window_s: 5.0
"""
VELOCITY = """schema_version: 1
test: velocity
name: velocity
velocity_x_m_s: 1.0
velocity_y_m_s: 0.0
duration_s: 10
trials: 2
settle_after_s: 3.0
"""


@pytest.fixture
def campaign(tmp_path: Path) -> Path:
    (tmp_path / "push.yaml").write_text(PUSH)
    (tmp_path / "velocity.yaml").write_text(VELOCITY)
    out = tmp_path / "camp"
    plan_campaign([tmp_path / "push.yaml", tmp_path / "velocity.yaml"], ["a"], out, robot="digit")
    for trial, values in [("push-a-+x-100N-200ms-r1", {"fell": "no"}), ("push-a-+x-100N-200ms-r2", {"fell": "no"}),
                          ("push-a-+x-100N-200ms-r3", {"fell": "no"}), ("push-a-+x-150N-200ms-r1", {"fell": "yes"}),
                          ("velocity-a-1mps-0mps-10s-r1", {"distance_m": "11.2", "positive_work_j": "1500"}),
                          ("velocity-a-1mps-0mps-10s-r2", {"distance_m": "11.4", "positive_work_j": "1600"})]:
        record_trial(load_campaign(out), trial, values)
    return out


def test_report_of_a_recorded_campaign(campaign, tmp_path):
    res = build_report([campaign], tmp_path / "rep", robot_mass_kg=48.0)
    doc = json.loads(res.summary.read_text())
    push = {r["force_n"]: r for r in doc["push"]}
    assert (push[100.0]["trials"], push[100.0]["successes"]) == (3, 3)
    # First failure at 150 N: the two remaining repeats are not run and not counted.
    assert (push[150.0]["trials"], push[150.0]["successes"], push[150.0]["not_run"]) == (1, 0, 2)
    vel = doc["velocity"][0]
    assert vel["velocity_m_s_mean"] == pytest.approx(1.13)
    en = doc["energy"][0]
    assert en["energy_j_per_m_mean"] == pytest.approx((1500 / 11.2 + 1600 / 11.4) / 2)
    assert en["cost_of_transport_mean"] == pytest.approx((1500 / 11.2 + 1600 / 11.4) / 2 / (48 * 9.80665))
    camp = doc["campaigns"][0]
    assert {p["name"] for p in camp["protocols"]} == {"push", "velocity"}
    assert all(p["hash"].startswith("sha256:") for p in camp["protocols"])
    assert camp["counts"] == {"planned": 8, "done": 6, "not_run": 2, "pending": 0, "excluded": 0,
                              "aborted": 0, "invalid": 0}


def test_cli_report_wiring(campaign, tmp_path):
    from sawbench.cli.main import app

    out = tmp_path / "cli-rep"
    r = CliRunner().invoke(app, ["report", str(campaign), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert (out / "report.html").is_file() and (out / "summary.json").is_file()
    r = CliRunner().invoke(app, ["report", "--help"])
    assert "Example:" in r.output and "sawbench report" in r.output


def test_cli_missing_campaign_is_a_clean_error(tmp_path, capsys):
    from sawbench.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(["report", str(tmp_path / "nope"), "--out", str(tmp_path / "o")])
    assert exc.value.code == 2


def test_same_controller_in_two_campaigns_is_kept_apart():
    df = pd.DataFrame({"campaign_id": ["jan", "feb", "feb"], "controller": ["a", "a", "b"],
                       "source": ["hardware"] * 3})
    out = label_campaigns(df)
    assert list(out["controller"]) == ["a [jan]", "a [feb]", "b"]
    assert list(label_campaigns(df, pool=True)["controller"]) == ["a", "a", "b"]


def test_suspicious_values_and_protocol_mismatch_are_warned():
    base = dict(campaign_id="c", controller="a", source="hardware", status="done")
    df = pd.DataFrame([
        {**base, "trial_id": "r1", "test": "rotation", "protocol": "rotation", "protocol_hash": "h1",
         "omega_rad_s": 0.5, "duration_s": 1.0, "angle_error_deg": 120.0, "drift_m": 0.0},
        {**base, "trial_id": "v1", "test": "velocity", "protocol": "velocity", "protocol_hash": "h2",
         "velocity_x_m_s": 1.0, "velocity_y_m_s": 0.0, "duration_s": 10.0, "distance_m": 1.0},
        {**base, "trial_id": "p1", "test": "push", "protocol": "push", "protocol_hash": "h3", "direction": "+x",
         "force_n": 100.0, "duration_ms": 200.0, "fell": False, "measured_force_n": 130.0},
        {**base, "campaign_id": "d", "trial_id": "p2", "test": "push", "protocol": "push", "protocol_hash": "h4",
         "direction": "+x", "force_n": 100.0, "duration_ms": 200.0, "fell": False},
    ])
    w = report_warnings(df)
    msgs = " | ".join(w["message"])
    assert "|angular error| 120 deg exceeds 90 deg" in msgs
    assert "distance 1 m is outside 0.5-1.5 x the commanded distance" in msgs
    assert "measured_force_n 130 N differs from nominal 100 N" in msgs
    assert (w["category"] == "protocol mismatch").sum() == 1
