"""``record --log`` with bags, MCAP and mocap CSVs: energy, rotation, drift and distance recorded.

Every expected value is computed from the closed-form motion written into the log
(tests/logs/bagfixtures.py), not by sawbench.
"""
from __future__ import annotations

import hashlib
import math

import numpy as np
import pandas as pd
import pytest

from logs.bagfixtures import (A, B, JOINTS, PHIS, W, command_messages, joint_state, ns, odometry, positive_work,
                              tf_message, turn_path, typestore, walk_path, write_bag)
from paths import PROTOCOLS
from sawbench.campaign import plan_campaign
from sawbench.cli.main import main
from sawbench.records import Store, load_records

WALK_TRIAL = "velocity-a-1mps-0mps-10s-r1"      # 1 m/s for 10 s, measures energy too
TURN_TRIAL = "rotation-a-0.5rads-5s-r1"         # 0.5 rad/s for 5 s
SETTLE_AFTER_S = 3.0                             # the shipped protocols' settle_after_s
CIRCLE_R = 0.6096 / 2

TOPICS_YAML = """\
ros:
  joint_states: /joint_states
  command: {topic: /cmd_vel}
pose: {source: odometry, topic: /odom}
"""
TF_YAML = """\
ros: {joint_states: null}
pose: {source: tf, world: odom, base: base_link, feet: [left_foot, right_foot]}
"""


@pytest.fixture
def campaign(tmp_path):
    return plan_campaign([PROTOCOLS / "velocity.yaml", PROTOCOLS / "energy.yaml", PROTOCOLS / "rotation.yaml"],
                         ["a"], tmp_path / "c")


def _walk_bag(tmp_path, kind="mcap", v=0.93, u=-0.04, yaw0=0.4, a=1.0, b=11.0, end=14.5, rate=250.0):
    ts = typestore(kind)
    t = np.arange(0, int(end * rate) + 1) / rate
    joints = []
    for ti in t:
        joints.append((ns(ti), joint_state(ts, ns(ti), JOINTS, [A * math.sin(W * ti)] * 4,
                                           [B * math.sin(W * ti + p) for p in PHIS])))
    tp = t[::5]  # odometry at 50 Hz
    xy = walk_path(tp, a, b, v, u, yaw0, coast=0.4)
    odom = [(ns(ti), odometry(ts, ns(ti), x, y, yaw0)) for ti, (x, y) in zip(tp, xy)]
    streams = {"/joint_states": ("sensor_msgs/msg/JointState", joints), "/odom": ("nav_msgs/msg/Odometry", odom),
               "/cmd_vel": ("geometry_msgs/msg/Twist", command_messages(ts, a, b, end, vx=1.0))}
    bag = write_bag(tmp_path / f"walk_{kind}", kind, streams)
    expected = {"distance_m": v * (b - a) + v / 2 * 0.4, "lateral_offset_m": u * (b - a) + u / 2 * 0.4,
                "positive_work_j": sum(positive_work(A, B, p, b - a, W) for p in PHIS)}
    return bag, expected


def _turn_bag(tmp_path, kind, rate=0.47, yaw0=-3.0, foot_r=0.25, a=1.5, duration=5.0):
    ts = typestore(kind)
    b = a + duration
    t = np.arange(0, int((b + 4.0) * 100) + 1) / 100.0
    xy, yaw = turn_path(t, a, b, rate, yaw0, slide=(0.1, 0.06))
    tf = [(ns(ti), tf_message(ts, ns(ti), [("odom", "base_link", (x, y, 0.9), yw)]))
          for ti, (x, y), yw in zip(t, xy, yaw)]
    static = [(ns(0.0), tf_message(ts, ns(0.0), [("base_link", "left_foot", (0.0, foot_r, -0.9), 0.0),
                                                 ("base_link", "right_foot", (0.0, -foot_r, -0.9), 0.0)]))]
    streams = {"/tf": ("tf2_msgs/msg/TFMessage", tf), "/tf_static": ("tf2_msgs/msg/TFMessage", static),
               "/cmd_vel": ("geometry_msgs/msg/Twist", command_messages(ts, a, b, b + 4.0, wz=0.5))}
    bag = write_bag(tmp_path / f"turn_{kind}", kind, streams)
    yaw_end = yaw0 + rate * duration
    n = np.array([-math.sin(yaw_end), math.cos(yaw_end)])
    slide = np.array([0.1, 0.06])
    drift = max(0.0, max(np.hypot(*(slide + foot_r * n)), np.hypot(*(slide - foot_r * n))) - CIRCLE_R)
    return bag, {"actual_rotation_deg": math.degrees(rate * duration), "drift_m": float(drift)}


def _yaml(tmp_path, text, name="topics.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _storage_file(bag):
    return bag if bag.is_file() else next(f for f in bag.iterdir() if f.suffix in (".mcap", ".db3"))


def test_a_walk_bag_folder_records_energy_distance_and_offset_with_hash_and_method(tmp_path, campaign, capsys):
    bag, expected = _walk_bag(tmp_path)
    main(["record", str(campaign.path), "--trial", WALK_TRIAL, "--log", str(bag),
          "--log-format", str(_yaml(tmp_path, TOPICS_YAML))])
    out = capsys.readouterr().out
    assert "energy:" in out and "distance_m:" in out
    with Store.open(campaign.path) as st:
        rec = st.latest(WALK_TRIAL)
    assert rec.positive_work_j == pytest.approx(expected["positive_work_j"], rel=1e-4)
    assert rec.distance_m == pytest.approx(expected["distance_m"], abs=1e-9)
    assert rec.lateral_offset_m == pytest.approx(expected["lateral_offset_m"], abs=1e-9)
    assert tuple(rec.window_s) == pytest.approx((1.0, 11.0))
    storage = _storage_file(bag)
    assert rec.log_sha256 == hashlib.sha256(storage.read_bytes()).hexdigest()
    assert (campaign.path / rec.log_file).read_bytes() == storage.read_bytes()
    assert "/odom" in rec.log_method and "/joint_states" in rec.log_method and "/cmd_vel" in rec.log_method
    assert "3 s after the stand command" in rec.log_method
    df = load_records(campaign.path).set_index("trial_id")
    assert df.loc[WALK_TRIAL, "distance_m"] == pytest.approx(expected["distance_m"], abs=1e-9)
    assert "/odom" in df.loc[WALK_TRIAL, "log_method"]


@pytest.mark.parametrize("kind", ["sqlite3", "ros1"])
def test_a_rotation_from_tf_frames_records_angle_error_and_drift(tmp_path, campaign, kind):
    bag, expected = _turn_bag(tmp_path, kind)
    log = _storage_file(bag)  # the .db3 file or the .bag file itself
    main(["record", str(campaign.path), "--trial", TURN_TRIAL, "--log", str(log),
          "--log-format", str(_yaml(tmp_path, TF_YAML))])
    with Store.open(campaign.path) as st:
        rec = st.latest(TURN_TRIAL)
    commanded = math.degrees(0.5 * 5.0)
    assert rec.actual_rotation_deg == pytest.approx(expected["actual_rotation_deg"], abs=1e-6)
    assert rec.angle_error_deg == pytest.approx(expected["actual_rotation_deg"] - commanded, abs=1e-5)
    assert rec.drift_m == pytest.approx(expected["drift_m"], abs=1e-9)
    assert expected["drift_m"] > 0.01
    assert rec.log_sha256 == hashlib.sha256(log.read_bytes()).hexdigest()
    assert "left_foot" in rec.log_method and "tf frame 'base_link'" in rec.log_method


def test_a_mocap_csv_with_a_given_window_records_the_rotation(tmp_path, campaign):
    rate, yaw0, foot_r, a, b = 0.52, 1.0, 0.22, 2.0, 7.0
    t = np.arange(0, 1300) / 100.0
    xy, yaw = turn_path(t, a, b, rate, yaw0, slide=(0.0, 0.0))
    frame = pd.DataFrame({"t_ms": t * 1000, "base.x": xy[:, 0], "base.y": xy[:, 1], "base.z": 0.9,
                          "base.yaw_deg": np.degrees((yaw + np.pi) % (2 * np.pi) - np.pi)})
    for name, sign in (("toe_l", 1), ("toe_r", -1)):
        frame[f"{name}.x"] = xy[:, 0] - sign * foot_r * np.sin(yaw)
        frame[f"{name}.y"] = xy[:, 1] + sign * foot_r * np.cos(yaw)
        frame[f"{name}.z"] = 0.0
    frame.to_csv(tmp_path / "vicon.csv", index=False)
    fmt = _yaml(tmp_path, "command: null\npose: {source: mocap, base: base, feet: [toe_l, toe_r], heading: yaw_deg,"
                          " time: {column: t_ms, unit: ms}}\n", "mocap.yaml")
    main(["record", str(campaign.path), "--trial", TURN_TRIAL, "--log", str(tmp_path / "vicon.csv"),
          "--log-format", str(fmt), "--window", f"{a}:{b}"])
    with Store.open(campaign.path) as st:
        rec = st.latest(TURN_TRIAL)
    assert rec.actual_rotation_deg == pytest.approx(math.degrees(rate * (b - a)), abs=1e-6)
    assert rec.drift_m == 0.0  # the feet stay on a 0.22 m circle, inside the 0.3048 m one
    assert "as given" in rec.log_method


def test_a_typed_value_within_tolerance_stays_and_the_log_value_is_noted(tmp_path, campaign):
    bag, expected = _walk_bag(tmp_path)
    typed = round(expected["distance_m"] + 0.03, 3)
    main(["record", str(campaign.path), "--trial", WALK_TRIAL, "--set", f"distance_m={typed}", "--log", str(bag),
          "--log-format", str(_yaml(tmp_path, TOPICS_YAML))])
    with Store.open(campaign.path) as st:
        rec = st.latest(WALK_TRIAL)
    assert rec.distance_m == typed
    assert f"measured {expected['distance_m']:g}" in rec.notes and "within 0.05" in rec.notes
    assert rec.lateral_offset_m == pytest.approx(expected["lateral_offset_m"], abs=1e-9)


def test_a_typed_value_beyond_tolerance_is_reported_and_nothing_is_stored(tmp_path, campaign, capsys):
    bag, expected = _walk_bag(tmp_path)
    typed = round(expected["distance_m"] + 0.5, 3)
    with pytest.raises(SystemExit) as exit_info:
        main(["record", str(campaign.path), "--trial", WALK_TRIAL, "--set", f"distance_m={typed}", "--log", str(bag),
              "--log-format", str(_yaml(tmp_path, TOPICS_YAML))])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"distance_m: typed {typed:g} but measured {expected['distance_m']:g}" in err
    assert "tolerance of 0.05" in err
    with Store.open(campaign.path) as st:
        assert st.count() == 0
    logs = campaign.path / "logs"
    assert not logs.exists() or not any(logs.iterdir())


@pytest.mark.parametrize("kind", ["mcap", "sqlite3", "ros1"])
def test_a_truncated_bag_is_refused_naming_the_file_and_nothing_is_stored(tmp_path, campaign, capsys, kind):
    bag, _ = _walk_bag(tmp_path, kind, end=12.0, rate=100.0)
    storage = _storage_file(bag)
    storage.write_bytes(storage.read_bytes()[:-4000])
    with pytest.raises(SystemExit) as exit_info:
        main(["record", str(campaign.path), "--trial", WALK_TRIAL, "--set", "distance_m=9.5", "--log", str(bag)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert str(bag) in err and "not a readable" in err
    with Store.open(campaign.path) as st:
        assert st.count() == 0
    logs = campaign.path / "logs"
    assert not logs.exists() or not any(logs.iterdir())


def test_logs_on_the_wrong_trials_are_refused_with_the_reason(tmp_path, campaign, capsys):
    bag, _ = _turn_bag(tmp_path, "mcap")
    with pytest.raises(SystemExit):
        main(["record", str(campaign.path), "--trial", TURN_TRIAL, "--log", str(bag)])
    assert "needs a pose source" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # a tf-only bag has no joint states for the walk's energy
        main(["record", str(campaign.path), "--trial", WALK_TRIAL, "--set", "distance_m=9.5", "--log", str(bag)])
    assert "no topic /joint_states" in capsys.readouterr().err
    with Store.open(campaign.path) as st:
        assert st.count() == 0


def test_a_typed_angle_error_is_compared_with_the_logged_rotation(tmp_path, campaign, capsys):
    bag, expected = _turn_bag(tmp_path, "mcap")
    error = expected["actual_rotation_deg"] - math.degrees(0.5 * 5.0)  # -8.6 deg: the robot turned slower
    fmt = str(_yaml(tmp_path, TF_YAML))
    with pytest.raises(SystemExit):
        main(["record", str(campaign.path), "--trial", TURN_TRIAL, "--set", f"angle_error_deg={error + 5:.2f}",
              "--log", str(bag), "--log-format", fmt])
    assert f"angle_error_deg: typed {round(error + 5, 2):g} but measured {round(error, 6):g}" in capsys.readouterr().err
    main(["record", str(campaign.path), "--trial", TURN_TRIAL, "--set", f"angle_error_deg={error + 1:.2f}",
          "--log", str(bag), "--log-format", fmt])
    with Store.open(campaign.path) as st:
        rec = st.latest(TURN_TRIAL)
    assert rec.angle_error_deg == round(error + 1, 2) and rec.actual_rotation_deg is None
    assert "within 2" in rec.notes
    assert rec.drift_m == pytest.approx(expected["drift_m"], abs=1e-9)


def test_an_import_row_takes_a_bag_folder_and_its_log_format(tmp_path, campaign):
    bag, expected = _walk_bag(tmp_path)
    fmt = _yaml(tmp_path, TOPICS_YAML)
    filled = tmp_path / "filled.csv"
    filled.write_text(f"trial_id,log,log_format\n{WALK_TRIAL},{bag.name},{fmt.name}\n")  # relative to the CSV
    from sawbench.records import import_results
    import_results(campaign, filled)
    with Store.open(campaign.path) as st:
        rec = st.latest(WALK_TRIAL)
    assert rec.distance_m == pytest.approx(expected["distance_m"], abs=1e-9)
    assert rec.positive_work_j == pytest.approx(expected["positive_work_j"], rel=1e-4)
