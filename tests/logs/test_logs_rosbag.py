"""Bags and MCAP files written with rosbags: energy, window and poses against closed-form motions."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from logs.bagfixtures import (A, B, JOINTS, KINDS, PHIS, W, command_messages, joint_state, ns, odometry,
                         positive_work, tf_message, turn_path, typestore, walk_path, write_bag)
from sawbench.errors import ValidationError
from sawbench.logs import (LogFormat, compute_energy, measure_rotation, measure_walk, read_log, read_log_data,
                           read_mocap_csv)
from sawbench.logs.formats import PoseSpec

JS = "sensor_msgs/msg/JointState"
TWIST = "geometry_msgs/msg/Twist"
WALK_A, WALK_B, END = 2.0, 7.0, 8.0
POSE_END = WALK_B + 4.0  # the pose streams run past the settling after the stand command
RATE = 500.0


# The piecewise-linear power between 500 Hz samples is within ~2e-5 of the exact sinusoids
# integral (error ~ (w dt)^2 / 12); the tolerances below leave room for that and no more.


def _expected_work(seconds: float = WALK_B - WALK_A) -> float:
    return sum(positive_work(A, B, phi, seconds, W) for phi in PHIS)


def _joint_messages(ts, times, split: bool = False, drop=()):
    """One JointState per time (all joints), or per time and leg (``split``); ``drop``: (k, joint) left out."""
    out = []
    for k, t in enumerate(times):
        eff, vel = [A * math.sin(W * t)] * len(JOINTS), [B * math.sin(W * t + phi) for phi in PHIS]
        groups = [range(2), range(2, 4)] if split else [range(4)]
        for g in groups:
            idx = [j for j in g if (k, JOINTS[j]) not in drop]
            if idx:
                out.append((ns(t), joint_state(ts, ns(t), [JOINTS[j] for j in idx], [eff[j] for j in idx],
                                               [vel[j] for j in idx])))
    return out


def _walk_bag(tmp_path, kind, times=None, **kw):
    ts = typestore(kind)
    times = np.arange(0, int(END * RATE) + 1) / RATE if times is None else times
    streams = {"/joint_states": (JS, _joint_messages(ts, times, **kw)),
               "/cmd_vel": (TWIST, command_messages(ts, WALK_A, WALK_B, END, vx=1.0))}
    return write_bag(tmp_path / f"walk_{kind}", kind, streams)


@pytest.mark.parametrize("kind", KINDS)
def test_energy_of_a_bag_matches_the_closed_form_and_the_window_comes_from_cmd_vel(tmp_path, kind):
    bag = _walk_bag(tmp_path, kind)
    result = compute_energy(bag)
    assert result.window_s == pytest.approx((WALK_A, WALK_B), abs=1e-9)
    assert result.window_from == "command"
    assert sorted(result.motors) == sorted(JOINTS)
    assert result.work_j == pytest.approx(_expected_work(), rel=5e-5)
    for j, phi in zip(JOINTS, PHIS):
        assert result.per_motor_j[j] == pytest.approx(positive_work(A, B, phi, WALK_B - WALK_A, W), rel=5e-5)


def test_a_bag_gives_the_same_work_as_the_same_samples_in_a_csv(tmp_path):
    times = np.arange(0, int(END * 200) + 1) / 200.0
    bag = _walk_bag(tmp_path, "mcap", times=times)
    cols = {"time_s": times}
    for j, phi in zip(JOINTS, PHIS):
        cols[f"{j}.torque_nm"] = A * np.sin(W * times)
        cols[f"{j}.velocity_rad_s"] = B * np.sin(W * times + phi)
    pd.DataFrame(cols).to_csv(tmp_path / "same.csv", index=False)
    from_bag = compute_energy(bag, window_s=(3.3, 6.71))
    from_csv = compute_energy(tmp_path / "same.csv", window_s=(3.3, 6.71))
    assert from_bag.work_j == pytest.approx(from_csv.work_j, rel=1e-12)


@pytest.mark.parametrize("kind", ["sqlite3", "ros1"])
def test_joints_in_separate_messages_and_missing_from_some_are_integrated_on_their_own_samples(tmp_path, kind):
    # legs published in two messages per stamp; the left knee misses 30 messages (not in a row)
    drop = {(k, "left_knee") for k in range(1500, 3300, 60)}
    bag = _walk_bag(tmp_path, kind, split=True, drop=drop)
    data = read_log_data(bag)
    assert len(data.motor_groups) == 2  # left knee on its own sample times
    result = data.energy((WALK_A, WALK_B))
    assert result.work_j == pytest.approx(_expected_work(), rel=1e-4)
    assert any("different sets of times" in n for n in data.notes)


def test_repeated_messages_are_dropped_and_conflicting_ones_refused(tmp_path):
    ts = typestore("mcap")
    times = np.arange(0, int(END * RATE) + 1) / RATE
    msgs = _joint_messages(ts, times)
    doubled = msgs + msgs[2000:2010]  # the same ten messages recorded twice
    streams = {"/joint_states": (JS, doubled), "/cmd_vel": (TWIST, command_messages(ts, WALK_A, WALK_B, END, vx=1.0))}
    data = read_log_data(write_bag(tmp_path / "dup", "mcap", streams))
    assert data.energy((WALK_A, WALK_B)).work_j == pytest.approx(_expected_work(), rel=5e-5)
    assert any("10 repeated message(s)" in n for n in data.notes)

    t = times[3000]
    clash = (ns(t), joint_state(ts, ns(t), list(JOINTS), [99.0] * 4, [1.0] * 4))
    streams["/joint_states"] = (JS, msgs + [clash])
    with pytest.raises(ValidationError, match="same stamp as the previous one with different values"):
        read_log_data(write_bag(tmp_path / "clash", "mcap", streams))


def test_a_gap_inside_the_window_is_an_error_naming_it_and_outside_is_not(tmp_path):
    times = np.arange(0, int(END * RATE) + 1) / RATE
    inside = _walk_bag(tmp_path / "in", "sqlite3", times=times[(times < 5.0) | (times > 5.5)])
    with pytest.raises(ValidationError, match="gap") as err:
        compute_energy(inside)
    assert "(t = 4.998 s) and t = 5.502 s" in str(err.value)
    outside = _walk_bag(tmp_path / "out", "sqlite3", times=times[(times < 7.3) | (times > 7.8)])
    assert compute_energy(outside).work_j == pytest.approx(_expected_work(), rel=5e-5)


def test_joint_filter_effort_unit_and_unknown_joints(tmp_path):
    bag = _walk_bag(tmp_path, "mcap")
    fmt = LogFormat.model_validate({"ros": {"joints": ["left_*"], "effort": {"unit": "mN*m"}}})
    result = compute_energy(bag, fmt=fmt)
    left = sum(positive_work(A, B, phi, WALK_B - WALK_A, W) for phi in PHIS[:2]) * 1e-3
    assert sorted(result.motors) == ["left_hip", "left_knee"]
    assert result.work_j == pytest.approx(left, rel=5e-5)
    only = compute_energy(bag, motors=["right_knee"])
    assert only.motors == ["right_knee"]
    assert only.work_j == pytest.approx(positive_work(A, B, PHIS[3], WALK_B - WALK_A, W), rel=5e-5)
    with pytest.raises(ValidationError, match="unknown motor"):
        compute_energy(bag, motors=["right_ankle"])
    with pytest.raises(ValidationError, match="no joint matches left_ankle"):
        compute_energy(bag, fmt=LogFormat.model_validate({"ros": {"joints": ["left_ankle"]}}))


def test_read_log_of_a_bag_has_the_command_channel_of_cmd_vel(tmp_path):
    log = read_log(_walk_bag(tmp_path, "ros1"))
    assert log.walking_window() == pytest.approx((WALK_A, WALK_B))
    assert log.motor_names == list(JOINTS)


@pytest.mark.parametrize("kind", KINDS)
def test_truncated_or_corrupt_bags_give_a_clear_error_naming_the_file(tmp_path, kind):
    bag = _walk_bag(tmp_path, kind)
    storage = bag if kind == "ros1" else next(f for f in bag.iterdir() if f.suffix in (".mcap", ".db3"))
    data = storage.read_bytes()
    storage.write_bytes(data[: len(data) // 3])
    with pytest.raises(ValidationError, match="not a readable") as err:
        read_log_data(bag)
    assert str(bag) in str(err.value)


def test_garbage_with_a_bag_suffix_and_a_missing_topic(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all" * 10)
    with pytest.raises(ValidationError, match=r"junk\.mcap: not a readable MCAP file"):
        read_log_data(junk)
    bag = _walk_bag(tmp_path, "mcap")
    with pytest.raises(ValidationError, match=r"no topic /robot/joints .*the bag has: /cmd_vel"):
        read_log_data(bag, LogFormat.model_validate({"ros": {"joint_states": "/robot/joints"}}))
    with pytest.raises(ValidationError, match="has type sensor_msgs/msg/JointState; the command window needs"):
        read_log_data(bag, LogFormat.model_validate({"ros": {"command": {"topic": "/joint_states"}}}))


# ---------------------------------------------------------------------------------------
# Poses
# ---------------------------------------------------------------------------------------

POSE_RATE = 100.0


@pytest.mark.parametrize("kind", KINDS)
def test_odometry_measures_distance_and_lateral_offset_of_a_straight_walk(tmp_path, kind):
    ts = typestore(kind)
    t = np.arange(0, int(POSE_END * POSE_RATE) + 1) / POSE_RATE
    v, u, yaw0 = 0.9, 0.05, 0.7
    xy = walk_path(t, WALK_A, WALK_B, v, u, yaw0, coast=0.4)
    odom = [(ns(ti), odometry(ts, ns(ti), x, y, yaw0)) for ti, (x, y) in zip(t, xy)]
    streams = {"/odom": ("nav_msgs/msg/Odometry", odom),
               "/cmd_vel": (TWIST, command_messages(ts, WALK_A, WALK_B, POSE_END, vx=1.0))}
    fmt = LogFormat.model_validate({"ros": {"joint_states": None}, "pose": {"source": "odometry"}})
    data = read_log_data(write_bag(tmp_path / "odom", kind, streams), fmt)
    window, _ = data.window(None)
    result = measure_walk(data.pose, window, 1.0, 0.0, settle_after_s=3.0)
    # v over the window, then v/2 for 0.4 s before the robot stands
    assert result.values["distance_m"] == pytest.approx(v * (WALK_B - WALK_A) + v / 2 * 0.4, abs=1e-9)
    assert result.values["lateral_offset_m"] == pytest.approx(u * (WALK_B - WALK_A) + u / 2 * 0.4, abs=1e-9)
    assert result.end_s == pytest.approx(WALK_B + 3.0)
    # measured only up to the stand command, the coast is not counted
    early = measure_walk(data.pose, window, 1.0, 0.0, settle_after_s=0.0)
    assert early.values["distance_m"] == pytest.approx(v * (WALK_B - WALK_A), abs=1e-9)


def _turn_tf_bag(tmp_path, kind, rate, yaw0, foot_r, end=POSE_END):
    ts = typestore(kind)
    t = np.arange(0, int(end * POSE_RATE) + 1) / POSE_RATE
    xy, yaw = turn_path(t, WALK_A, WALK_B, rate, yaw0)
    tf = [(ns(ti), tf_message(ts, ns(ti), [("odom", "base_link", (x, y, 0.9), yw)]))
          for ti, (x, y), yw in zip(t, xy, yaw)]
    static = [(ns(0.0), tf_message(ts, ns(0.0), [("base_link", "left_foot", (0.0, foot_r, -0.9), 0.0),
                                                 ("base_link", "right_foot", (0.0, -foot_r, -0.9), 0.0)]))]
    streams = {"/tf": ("tf2_msgs/msg/TFMessage", tf), "/tf_static": ("tf2_msgs/msg/TFMessage", static),
               "/cmd_vel": (TWIST, command_messages(ts, WALK_A, WALK_B, end, wz=0.5))}
    return write_bag(tmp_path / f"turn_{kind}", kind, streams)


def _expected_drift(rate, yaw0, foot_r, slide=(0.08, -0.05), radius=0.3048):
    yaw_end = yaw0 + rate * (WALK_B - WALK_A)
    n = np.array([-math.sin(yaw_end), math.cos(yaw_end)])
    feet = [np.array(slide) + foot_r * n, np.array(slide) - foot_r * n]  # relative to the start centre
    return max(0.0, max(float(np.hypot(*f)) for f in feet) - radius)


@pytest.mark.parametrize("kind", KINDS)
def test_tf_frames_measure_unwrapped_rotation_and_drift_of_a_turn(tmp_path, kind):
    rate, yaw0, foot_r = 0.9, 2.9, 0.3  # 4.5 rad: crosses ±π, more than half a turn
    fmt = LogFormat.model_validate({"ros": {"joint_states": None},
                                    "pose": {"source": "tf", "world": "odom", "base": "base_link",
                                             "feet": ["left_foot", "right_foot"]}})
    data = read_log_data(_turn_tf_bag(tmp_path, kind, rate, yaw0, foot_r), fmt)
    window, origin = data.window(None)
    assert origin == "command" and window == pytest.approx((WALK_A, WALK_B))
    result = measure_rotation(data.pose, window, 0.6096, settle_after_s=3.0)
    assert result.values["actual_rotation_deg"] == pytest.approx(math.degrees(rate * (WALK_B - WALK_A)), abs=1e-6)
    assert result.values["drift_m"] == pytest.approx(_expected_drift(rate, yaw0, foot_r), abs=1e-9)
    assert result.values["drift_m"] > 0.05


def test_a_frame_not_connected_to_the_world_is_named(tmp_path):
    fmt = LogFormat.model_validate({"ros": {"joint_states": None},
                                    "pose": {"source": "tf", "world": "map", "base": "base_link"}})
    with pytest.raises(ValidationError, match="'base_link' is not connected to 'map'.*stops at 'odom'"):
        read_log_data(_turn_tf_bag(tmp_path, "mcap", 0.5, 0.0, 0.2), fmt)


def _mocap_frame(t, rate, yaw0, foot_r, scale=1000.0):
    xy, yaw = turn_path(t, WALK_A, WALK_B, rate, yaw0)
    cols = {"time_s": t, "pelvis.x": xy[:, 0] * scale, "pelvis.y": xy[:, 1] * scale,
            "pelvis.z": np.full(t.size, 900.0), "pelvis.qx": 0.0, "pelvis.qy": 0.0,
            "pelvis.qz": np.sin(yaw / 2), "pelvis.qw": np.cos(yaw / 2)}
    for name, sign in (("lfoot", 1), ("rfoot", -1)):
        cols[f"{name}.x"] = (xy[:, 0] - sign * foot_r * np.sin(yaw)) * scale
        cols[f"{name}.y"] = (xy[:, 1] + sign * foot_r * np.cos(yaw)) * scale
        cols[f"{name}.z"] = 20.0
    cols["mode"] = np.where((t >= WALK_A) & (t < WALK_B), "turn", "stand")
    return pd.DataFrame(cols)


def test_a_mocap_csv_in_millimetres_with_occluded_markers_measures_the_turn(tmp_path):
    rate, yaw0, foot_r = -1.0, 0.2, 0.25
    t = np.arange(0, int(POSE_END * 120) + 1) / 120.0
    frame = _mocap_frame(t, rate, yaw0, foot_r)
    frame.loc[300:340, ["lfoot.x", "lfoot.y", "lfoot.z"]] = np.nan   # the left foot occluded for a while
    frame.to_csv(tmp_path / "mocap.csv", index=False)
    fmt = LogFormat.model_validate({"command": {"column": "mode", "walk": ["turn"], "stand": ["stand"]},
                                    "pose": {"source": "mocap", "base": "pelvis", "feet": ["lfoot", "rfoot"],
                                             "position_unit": "mm"}})
    data = read_log_data(tmp_path / "mocap.csv", fmt)
    window, _ = data.window(None)
    assert window == pytest.approx((WALK_A, WALK_B))
    result = measure_rotation(data.pose, window, 0.6096, settle_after_s=3.0)
    assert result.values["actual_rotation_deg"] == pytest.approx(math.degrees(rate * (WALK_B - WALK_A)), abs=1e-6)
    assert result.values["drift_m"] == pytest.approx(_expected_drift(rate, yaw0, foot_r), abs=1e-9)


def test_mocap_errors_name_the_file_and_column(tmp_path):
    t = np.arange(0, 200) / 100.0
    frame = _mocap_frame(t, 0.5, 0.0, 0.2)
    frame.drop(columns=["pelvis.qw"]).to_csv(tmp_path / "noq.csv", index=False)
    spec = PoseSpec(source="mocap", base="pelvis")
    with pytest.raises(ValidationError, match=r"noq\.csv: missing orientation column\(s\) pelvis\.qw"):
        read_mocap_csv(tmp_path / "noq.csv", spec)
    frame["pelvis.x"] = frame["pelvis.x"].astype(object)
    frame.loc[7, "pelvis.x"] = "n/a?"
    frame.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(ValidationError, match=r"bad\.csv: column 'pelvis\.x': non-numeric value 'n/a\?' at line 9"):
        read_mocap_csv(tmp_path / "bad.csv", spec)


def test_sparse_yaw_samples_are_refused_rather_than_miscounted(tmp_path):
    t = np.arange(0, 16, 1.0)  # 1 Hz while turning at 2.5 rad/s: 143 deg between samples
    frame = _mocap_frame(t, 2.5, 0.0, 0.2, scale=1.0)
    frame.to_csv(tmp_path / "sparse.csv", index=False)
    track, _ = read_mocap_csv(tmp_path / "sparse.csv", PoseSpec(source="mocap", base="pelvis"))
    with pytest.raises(ValidationError, match="too sparse"):
        measure_rotation(track, (WALK_A, WALK_B), 0.6096, 3.0, max_gap_factor=None)


def test_pose_source_validation_in_the_log_format():
    with pytest.raises(Exception, match="needs the fixed frame"):
        LogFormat.model_validate({"pose": {"source": "tf", "base": "base_link"}})
    with pytest.raises(Exception, match="feet are pose topics of the bag"):
        LogFormat.model_validate({"pose": {"source": "odometry", "feet": ["l"]}})


def test_a_corrupt_message_inside_a_well_formed_bag_is_a_clear_error(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = typestore("mcap")
    good = joint_state(ts, ns(0.0), list(JOINTS), [1.0] * 4, [1.0] * 4)
    with Writer(tmp_path / "bad", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/joint_states", JS, typestore=ts)
        w.write(conn, ns(0.0), ts.serialize_cdr(good, JS))
        w.write(conn, ns(0.01), b"\x00\x01\x00\x00garbage")  # a cut-off payload
    with pytest.raises(ValidationError, match=r"bad: not a readable MCAP file \(truncated or corrupt\?\)"):
        read_log_data(tmp_path / "bad")
