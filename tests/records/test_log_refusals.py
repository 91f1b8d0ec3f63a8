"""``record --log`` refuses what a log cannot measure: a walk planned to measure energy is never
stored done without it unless the log format says so, and a rotation without feet says how to
give the drift."""
from __future__ import annotations

import math

import numpy as np
import pytest

from logs.bagfixtures import command_messages, ns, odometry, turn_path, typestore, write_bag
from records.test_pose_logs import TURN_TRIAL, WALK_TRIAL, _walk_bag, _yaml, campaign  # noqa: F401 (fixture)
from sawbench.cli.main import main
from sawbench.records import Store

MISSPELT = """\
ros: {joint_states: /joint_state}
pose: {source: odometry, topic: /odom}
"""
WAIVED = """\
ros: {joint_states: null}
pose: {source: odometry, topic: /odom}
"""


def _record(campaign, *args):
    main(["record", str(campaign.path), *args])


def test_an_energy_walk_with_a_misspelt_joint_states_topic_is_refused(tmp_path, campaign, capsys):
    bag, _ = _walk_bag(tmp_path)
    with pytest.raises(SystemExit) as info:
        _record(campaign, "--trial", WALK_TRIAL, "--log", str(bag), "--log-format", str(_yaml(tmp_path, MISSPELT)))
    assert info.value.code == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "no topic /joint_state " in err and "close: /joint_states" in err and "joint_states: null" in err
    with Store.open(campaign.path) as st:
        assert st.count() == 0


def test_the_log_format_can_say_there_is_no_energy_and_the_record_says_so(tmp_path, campaign):
    bag, expected = _walk_bag(tmp_path)
    _record(campaign, "--trial", WALK_TRIAL, "--log", str(bag), "--log-format", str(_yaml(tmp_path, WAIVED)))
    with Store.open(campaign.path) as st:
        rec = st.latest(WALK_TRIAL)
    assert rec.status == "done" and rec.positive_work_j is None
    assert rec.distance_m == pytest.approx(expected["distance_m"], abs=1e-9)
    assert "positive_work_j: not measured, as the log format says (ros.joint_states: null)" in rec.log_method


def test_an_energy_walk_from_a_mocap_csv_is_refused_unless_energy_false(tmp_path, campaign, capsys):
    import pandas as pd

    t = np.arange(0, 1500) / 100.0
    frame = pd.DataFrame({"time_s": t, "base.x": np.clip(t - 1, 0, 10), "base.y": 0.0, "base.z": 0.9,
                          "base.yaw_deg": 0.0, "mode": np.where((t >= 1) & (t < 11), "walk", "stand")})
    frame.to_csv(tmp_path / "mocap.csv", index=False)
    fmt = "command: {column: mode}\npose: {source: mocap, base: base, heading: yaw_deg}\n"
    with pytest.raises(SystemExit):
        _record(campaign, "--trial", WALK_TRIAL, "--log", str(tmp_path / "mocap.csv"),
                "--log-format", str(_yaml(tmp_path, fmt)))
    err = " ".join(capsys.readouterr().err.split())
    assert "planned to measure energy" in err and "no motor samples" in err and "energy: false" in err
    _record(campaign, "--trial", WALK_TRIAL, "--log", str(tmp_path / "mocap.csv"),
            "--log-format", str(_yaml(tmp_path, fmt + "energy: false\n", "waived.yaml")))
    with Store.open(campaign.path) as st:
        rec = st.latest(WALK_TRIAL)
    assert rec.positive_work_j is None and rec.distance_m == pytest.approx(10.0, abs=1e-9)
    assert "not measured, as the log format says (energy: false)" in rec.log_method


def test_a_rotation_from_odometry_without_feet_says_how_to_give_the_drift(tmp_path, campaign, capsys):
    ts = typestore("mcap")
    t = np.arange(0, 1100) / 100.0
    xy, yaw = turn_path(t, 1.5, 6.5, 0.5, 0.0)
    odom = [(ns(ti), odometry(ts, ns(ti), x, y, yw)) for ti, (x, y), yw in zip(t, xy, yaw)]
    bag = write_bag(tmp_path / "turn", "mcap", {"/odom": ("nav_msgs/msg/Odometry", odom),
                                                "/cmd_vel": ("geometry_msgs/msg/Twist",
                                                             command_messages(ts, 1.5, 6.5, 10.9, wz=0.5))})
    fmt = _yaml(tmp_path, "ros: {joint_states: null}\npose: {source: odometry}\n")
    with pytest.raises(SystemExit):
        _record(campaign, "--trial", TURN_TRIAL, "--log", str(bag), "--log-format", str(fmt))
    err = " ".join(capsys.readouterr().err.split())
    assert "gives the rotation but no drift_m" in err and "--set drift_m=" in err
    assert "/mocap/left_foot/pose" in err and "source: tf" in err
    _record(campaign, "--trial", TURN_TRIAL, "--log", str(bag), "--log-format", str(fmt), "--set", "drift_m=0.04")
    with Store.open(campaign.path) as st:
        rec = st.latest(TURN_TRIAL)
    assert rec.drift_m == 0.04 and rec.actual_rotation_deg == pytest.approx(math.degrees(2.5), abs=1e-6)
