"""The reward audit: a synthetic trace with known motion against hand-computed term means,
the phase split, terms the trace cannot give, and a real default-biped trial end to end."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sawbench.errors import ValidationError
from sawbench.reward import RewardTargets, paper_reward_spec
from sawbench.reward.audit import MISSING_INPUTS, NO_TORQUE_LIMITS, audit_rows, audit_trace, control_rows
from sim_campaigns import SIM, simulate_biped

DT = 0.02
N = 100
W = {name: t.weight for name, t in paper_reward_spec().used_terms().items()}


def _quat_yaw(yaw):
    return np.column_stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)])


def synthetic_trace():
    """100 control steps of 20 ms, in four parts (rows):

    - 0-24 standing still, both feet down;
    - 25-49 walking: command c_x 0.5 m/s, the base moves at 0.4 m/s; the right foot is in
      the air at rows 26-40 (0.3 s) and touches down at row 41;
    - 50-74 turning: c_yaw 0.5 rad/s, the base turns at that rate but 0.1 rad behind;
    - 75-99 standing, base at the commanded heading 0.25 rad; a push on rows 80-84.

    Base height 0.9 m throughout; two motors with torques 10 and -20 N·m. Plus one event row
    off the grid and one motor-only row (NaN state) that the audit must ignore.
    """
    i = np.arange(N)
    t = i * DT
    cmd = np.zeros((N, 3))
    cmd[25:50, 0] = 0.5
    cmd[50:75, 2] = 0.5
    yaw = np.zeros(N)
    yaw[50:75] = 0.5 * DT * (i[50:75] - 50) - 0.1
    yaw[75:] = 0.25
    vx = np.where((i >= 25) & (i < 50), 0.4, 0.0)
    left = np.ones(N)
    right = np.ones(N)
    right[26:41] = 0.0
    push = np.zeros(N)
    push[80:85] = 150.0
    q = _quat_yaw(yaw)
    cols = {"time_s": t, "base.z_m": np.full(N, 0.9), "base.vx_m_s": vx, "base.vy_m_s": np.zeros(N),
            "base.vz_m_s": np.zeros(N), "command.vx_m_s": cmd[:, 0], "command.vy_m_s": cmd[:, 1],
            "command.yaw_rate_rad_s": cmd[:, 2], "left.contact": left, "right.contact": right,
            "push.fx_n": push, "push.fy_n": np.zeros(N), "push.fz_n": np.zeros(N),
            "m1.torque_nm": np.full(N, 10.0), "m2.torque_nm": np.full(N, -20.0)}
    for k, name in enumerate(("base.qw", "base.qx", "base.qy", "base.qz")):
        cols[name] = q[:, k]
    # an event row between grid times and a motor-only row: wild values that would show
    extra = {k: np.array([v[30], v[30]]) for k, v in cols.items()}
    extra["time_s"] = np.array([30 * DT + 0.007, 30 * DT + 0.013])
    extra["base.vx_m_s"] = np.array([50.0, np.nan])
    extra["base.z_m"] = np.array([0.1, np.nan])
    order = np.argsort(np.concatenate([cols["time_s"], extra["time_s"]]), kind="stable")
    cols = {k: np.concatenate([v, extra[k]])[order] for k, v in cols.items()}
    meta = {"trial_id": "synthetic", "test": "push", "controller": "hand", "feet": ["right", "left"],
            "motors": ["m1", "m2"], "full_rows_every_s": DT}
    return cols, meta


TARGETS = RewardTargets(base_height_m=1.0, torque_max_nm=[100.0, 100.0], feet_pos_m=np.zeros((2, 3)))


@pytest.fixture(scope="module")
def audit():
    cols, meta = synthetic_trace()
    return audit_trace(cols, meta, targets=TARGETS, recovery_window_s=0.1)


def test_control_rows_keep_the_grid_only():
    cols, meta = synthetic_trace()
    rows, dt = control_rows(cols, meta)
    assert dt == DT and rows.size == N
    assert np.allclose(cols["time_s"][rows], np.arange(N) * DT)


def test_phases_split_by_command_and_push(audit):
    steps = {p: s["steps"] for p, s in audit["phases"].items()}
    # standing: rows 0-24, 75-79, 90-99; after the push: 80-89 (onset 1.6 s, released at
    # 1.7 s, recovery window 0.1 s)
    assert steps == {"standing": 40, "walking": 25, "turning": 25, "after_push": 10}
    assert audit["trial"]["steps"] == N
    assert audit["trial"]["duration_s"] == pytest.approx(N * DT)


def test_term_means_by_hand(audit):
    walk, turn, stand = audit["phases"]["walking"]["terms"], audit["phases"]["turning"]["terms"], \
        audit["phases"]["standing"]["terms"]
    # velocity: walking e^{-5·(0.4-0.5)²}; standing and turning: no motion, no command error
    assert walk["x_velocity"] == pytest.approx(math.exp(-0.05))
    assert walk["y_velocity"] == pytest.approx(1.0)
    assert stand["x_velocity"] == pytest.approx(1.0) and turn["x_velocity"] == pytest.approx(1.0)
    # yaw: 0.1 rad behind the commanded heading while turning, qd = sin²(0.05)
    assert turn["yaw_orientation"] == pytest.approx(math.exp(-300 * math.sin(0.05) ** 2))
    assert walk["yaw_orientation"] == pytest.approx(1.0) and stand["yaw_orientation"] == pytest.approx(1.0)
    assert audit["trial"]["terms"]["roll_pitch_orientation"] == pytest.approx(1.0)
    # contact: walking row 25 has never had a single contact (0); rows 26-40 single; 41-49 within 0.2 s
    assert walk["feet_contact"] == pytest.approx(24 / 25)
    # turning: row 50 is 0.2 s after the last single contact (row 40), then 0
    assert turn["feet_contact"] == pytest.approx(1 / 25)
    assert stand["feet_contact"] == 1.0
    # height 0.9 against 1.0
    assert audit["trial"]["terms"]["base_height"] == pytest.approx(math.exp(-2.0), rel=1e-6)
    # one touchdown after 0.3 s in the air: (0.3 - 0.4) at one of 25 walking steps
    assert walk["feet_airtime"] == pytest.approx(-0.1 / 25)
    assert turn["feet_airtime"] == 0.0 and stand["feet_airtime"] == 1.0
    # acceleration: 0.4 m/s on and off between rows 24/25 and 49/50, 20 m/s² once in each phase
    assert walk["base_acceleration"] == pytest.approx((24 + math.exp(-0.2)) / 25)
    assert turn["base_acceleration"] == pytest.approx((24 + math.exp(-0.2)) / 25)
    assert audit["trial"]["terms"]["base_acceleration"] == pytest.approx((98 + 2 * math.exp(-0.2)) / 100)
    # torque: mean of 10/100 and 20/100
    assert audit["trial"]["terms"]["torque"] == pytest.approx(math.exp(-0.02 * 0.15))


def test_weighted_total_by_hand(audit):
    walk = audit["phases"]["walking"]
    by_hand = (W["x_velocity"] * math.exp(-0.05) + W["y_velocity"] + W["yaw_orientation"]
               + W["roll_pitch_orientation"] + W["feet_contact"] * 24 / 25 + W["base_height"] * math.exp(-2.0)
               + W["feet_airtime"] * (-0.1 / 25) + W["base_acceleration"] * (24 + math.exp(-0.2)) / 25
               + W["torque"] * math.exp(-0.003))
    assert walk["total"] == pytest.approx(by_hand, rel=1e-6)
    assert walk["weighted"]["x_velocity"] == pytest.approx(0.15 * math.exp(-0.05))


def test_missing_inputs_are_null_with_reasons(audit):
    for name in MISSING_INPUTS:
        assert audit["trial"]["terms"][name] is None
        assert all(s["terms"][name] is None for s in audit["phases"].values())
        assert audit["missing"][name] == MISSING_INPUTS[name]
    assert audit["missing_weight"] == pytest.approx(W["feet_orientation"] + W["feet_position"] + W["arm"]
                                                    + W["action_difference"])
    assert audit["phases"]["after_push"]["terms"]["torque"] is not None
    json.dumps(audit, allow_nan=False)  # a JSON document, no NaN


def test_without_targets_torque_is_null_and_height_from_the_first_row():
    cols, meta = synthetic_trace()
    a = audit_trace(cols, meta)
    assert a["trial"]["terms"]["torque"] is None and a["missing"]["torque"] == NO_TORQUE_LIMITS
    assert a["base_height_target_m"] == pytest.approx(0.9)
    assert a["trial"]["terms"]["base_height"] == pytest.approx(1.0)
    # no recovery window: after the push to the end of the trial
    assert a["phases"]["after_push"]["steps"] == 20 and a["phases"]["standing"]["steps"] == 30


def test_rows_long_form(audit):
    rows = audit_rows(audit)
    phases = {r["phase"] for r in rows}
    assert phases == {"trial", "standing", "walking", "turning", "after_push"}
    total = [r for r in rows if r["phase"] == "walking" and r["term"] == "total"][0]
    assert total["mean"] == audit["phases"]["walking"]["total"]


def test_bad_traces_are_refused_clearly():
    cols, meta = synthetic_trace()
    with pytest.raises(ValidationError, match="exactly two feet"):
        audit_trace(cols, {**meta, "feet": ["left"]})
    broken = {k: v for k, v in cols.items() if k != "base.qw"}
    with pytest.raises(ValidationError, match="base.qw"):
        audit_trace(broken, meta, where="x.parquet")


# -- a real simulated trial of the default biped, end to end --------------------------------

PROTOCOLS = {
    "velocity.yaml": "test: velocity\nvelocity_x_m_s: 0.5\nduration_s: 1\ntrials: 1\nsettle_s: 0.5\n"
                     "settle_after_s: 0.5\n" + SIM,
    "push.yaml": "test: push\ndirections: ['+x']\nforces: [{force_n: 79}]\ndurations_ms: [200]\n"
                 "trials_per_condition: 1\nstop_rule: none\nsettle_s: 0.6\nrecovery_window_s: 0.8\n" + SIM,
}


@pytest.fixture(scope="module")
def biped(tmp_path_factory):
    """A default-biped campaign of one short walk and one push, simulated."""
    path, _ = simulate_biped(tmp_path_factory.mktemp("audit"), PROTOCOLS, seed=3)
    return path


def test_audit_of_a_simulated_campaign(biped):
    from sawbench.report.render.reward_audit import audit_campaign, audit_trial, controller_tables
    from sawbench.sim.trace import read_trace, trace_path

    frame = audit_campaign(biped)
    assert set(frame["trial_id"]) == {"velocity-default-0.5mps-0mps-1s-r1", "push-default-+x-79N-200ms-r1"}
    walk = audit_trial(biped, "velocity-default-0.5mps-0mps-1s-r1")
    # 0.5 s settle, 1 s walk, 0.5 s after: the walking phase is the commanded second
    assert walk["phases"]["walking"]["duration_s"] == pytest.approx(1.0, abs=0.03)
    assert walk["phases"]["turning"]["steps"] == 0 and walk["phases"]["after_push"]["steps"] == 0
    tr = read_trace(trace_path(biped, "velocity-default-0.5mps-0mps-1s-r1"))
    # the trace has rows every 10 ms (a 500 Hz controller); the audit reads them at the reward's 20 ms
    assert tr.meta["full_rows_every_s"] == pytest.approx(0.01) and walk["dt_s"] == 0.02
    # x velocity while walking, recomputed from the trace's own walking rows (heading ≈ world x here)
    full = tr.full_rows() & (tr.columns["command.vx_m_s"] > 0)
    t = tr.time_s[full]
    on_grid = np.abs(t / walk["dt_s"] - np.round(t / walk["dt_s"])) < 1e-4
    vx = tr.columns["base.vx_m_s"][full][on_grid]
    assert walk["phases"]["walking"]["terms"]["x_velocity"] == pytest.approx(
        np.mean(np.exp(-5 * (vx - 0.5) ** 2)), abs=0.02)
    push = audit_trial(biped, "push-default-+x-79N-200ms-r1")
    # the 200 ms push and the 0.8 s recovery window, to the end of the trial
    assert push["phases"]["after_push"]["duration_s"] == pytest.approx(1.0, abs=0.03)
    assert push["recovery_window_s"] == 0.8
    for a in (walk, push):
        for name, value in a["trial"]["terms"].items():
            assert (value is None) == (name in a["missing"])
    tables = controller_tables(frame)
    assert list(tables) == ["default"]
    assert tables["default"].loc["total", "walking"] == pytest.approx(walk["phases"]["walking"]["total"])


def test_report_section_and_cli(biped, tmp_path):
    from typer.testing import CliRunner

    from sawbench.cli.main import app
    from sawbench.report.build import build_report

    res = build_report([biped], tmp_path / "report")
    html = res.html.read_text(encoding="utf-8")
    assert 'id="reward-audit"' in html and "feet airtime" in html
    # its tables are as wide as the terms and phases make them: they scroll in their own box on a phone
    from bs4 import BeautifulSoup
    audit = BeautifulSoup(html, "html.parser").select("#reward-audit table")
    assert audit and all("table-scroll" in t.parent.get("class", []) for t in audit)
    out = CliRunner().invoke(app, ["trace", str(biped), "push-default-+x-79N-200ms-r1", "--reward", "--json"])
    assert out.exit_code == 0, out.output
    doc = json.loads(out.output)
    # from the physics (the trial run again): every term but the torque controller's action difference
    assert doc["source"] == "physics" and doc["replay_matches_trace"]
    assert doc["phases"]["after_push"]["steps"] > 0 and doc["trial"]["terms"]["arm"] == 1.0
    text = CliRunner().invoke(app, ["trace", str(biped), "push-default-+x-79N-200ms-r1", "--reward", "--from-trace"])
    assert text.exit_code == 0 and "after push" in text.output and "arm: not computed" in text.output
