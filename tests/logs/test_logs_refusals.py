"""Logs refuse what they cannot measure: two publishers of one joint, stamps going backwards, an
energy walk without motor samples, a rotation without feet, a truncated bag (with how to repair
it). Real bags written with ``rosbags``; the accepted cases are checked against closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from logs.bagfixtures import (A, B, JOINTS, PHIS, W, command_messages, joint_state, ns, odometry, positive_work,
                              tf_message, turn_path, typestore, write_bag)
from sawbench.errors import ValidationError
from sawbench.logs import LogFormat, compute_energy, measure_rotation, read_log_data

JS = "sensor_msgs/msg/JointState"
TWIST = "geometry_msgs/msg/Twist"
POSE = "geometry_msgs/msg/PoseStamped"
WALK_A, WALK_B, END, RATE = 2.0, 7.0, 8.0, 200.0


def _expected_work() -> float:
    return sum(positive_work(A, B, phi, WALK_B - WALK_A, W) for phi in PHIS)


def _joints(ts, times, gain=1.0, offset_s=0.0):
    """One JointState of every joint per time; ``gain`` scales the effort (a second publisher's view)."""
    return [(ns(t + offset_s), joint_state(ts, ns(t + offset_s), list(JOINTS), [gain * A * math.sin(W * t)] * 4,
                                           [B * math.sin(W * t + phi) for phi in PHIS])) for t in times]


def _two_publisher_bag(tmp_path, kind, gain=0.0):
    """/joint_states from two publishers of the same joints: a driver, and a bridge that republishes them
    half a sample later (with effort × ``gain``)."""
    ts = typestore(kind)
    times = np.arange(0, int(END * RATE) + 1) / RATE
    pubs = {"/driver": _joints(ts, times), "/bridge": _joints(ts, times, gain, offset_s=0.5 / RATE)}
    cmd = command_messages(ts, WALK_A, WALK_B, END, vx=1.0)
    rows = sorted([(t, "/joint_states", pub, m) for pub, msgs in pubs.items() for t, m in msgs]
                  + [(t, "/cmd_vel", None, m) for t, m in cmd], key=lambda r: r[0])
    if kind == "ros1":
        from rosbags.rosbag1 import Writer

        path = tmp_path / "two.bag"
        with Writer(path) as w:
            conns = {pub: w.add_connection("/joint_states", JS, typestore=ts, callerid=pub) for pub in pubs}
            conns[None] = w.add_connection("/cmd_vel", TWIST, typestore=ts)
            for t, topic, pub, msg in rows:
                w.write(conns[pub], t, ts.serialize_ros1(msg, JS if pub else TWIST))
        return path
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer

    def qos(depth):
        never = QosTime(sec=0, nsec=0)
        return [Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE, QosDurability.VOLATILE, never, never,
                    QosLiveliness.AUTOMATIC, never, False)]
    path = tmp_path / f"two_{kind}"
    plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {pub: w.add_connection("/joint_states", JS, typestore=ts, offered_qos_profiles=qos(10 + k))
                 for k, pub in enumerate(pubs)}
        conns[None] = w.add_connection("/cmd_vel", TWIST, typestore=ts)
        for t, topic, pub, msg in rows:
            w.write(conns[pub], t, ts.serialize_cdr(msg, JS if pub else TWIST))
    return path


@pytest.mark.parametrize("kind", ["ros1", "mcap", "sqlite3"])
def test_two_publishers_of_the_same_joints_are_refused_naming_them(tmp_path, kind):
    bag = _two_publisher_bag(tmp_path, kind)
    with pytest.raises(ValidationError, match="published by more than one publisher") as err:
        compute_energy(bag)
    names = ("/driver", "/bridge") if kind == "ros1" else ("connection 1", "connection 2")
    assert all(n in str(err.value) for n in names) and "ros.publisher" in str(err.value)
    # picking one publisher measures its samples alone: the closed form of the driver's motion
    fmt = LogFormat.model_validate({"ros": {"publisher": names[0]}})
    assert compute_energy(bag, fmt=fmt).work_j == pytest.approx(_expected_work(), rel=2e-4)
    bridge = compute_energy(bag, fmt=LogFormat.model_validate({"ros": {"publisher": names[1]}}))
    assert bridge.work_j == 0.0  # the bridge's efforts are zero (gain 0)
    with pytest.raises(ValidationError, match="no publisher '/nobody'"):
        compute_energy(bag, fmt=LogFormat.model_validate({"ros": {"publisher": "/nobody"}}))


def test_joints_split_over_publishers_are_not_duplicates(tmp_path):
    from rosbags.rosbag1 import Writer

    ts = typestore("ros1")
    times = np.arange(0, int(END * RATE) + 1) / RATE
    path = tmp_path / "split.bag"
    with Writer(path) as w:
        legs = {side: w.add_connection("/joint_states", JS, typestore=ts, callerid=f"/{side}_leg")
                for side in ("left", "right")}
        cmd = w.add_connection("/cmd_vel", TWIST, typestore=ts)
        rows = []
        for t in times:
            for side, idx in (("left", (0, 1)), ("right", (2, 3))):
                rows.append((ns(t), legs[side], joint_state(ts, ns(t), [JOINTS[j] for j in idx],
                                                            [A * math.sin(W * t)] * 2,
                                                            [B * math.sin(W * t + PHIS[j]) for j in idx]), JS))
        rows += [(t, cmd, m, TWIST) for t, m in command_messages(ts, WALK_A, WALK_B, END, vx=1.0)]
        for t, conn, msg, typ in sorted(rows, key=lambda r: r[0]):
            w.write(conn, t, ts.serialize_ros1(msg, typ))
    result = compute_energy(path)
    assert sorted(result.motors) == sorted(JOINTS)
    assert result.work_j == pytest.approx(_expected_work(), rel=2e-4)


@pytest.mark.parametrize("kind", ["mcap", "ros1"])
def test_header_stamps_going_backwards_are_refused_and_receive_orders_by_arrival(tmp_path, kind):
    ts = typestore(kind)
    times = np.arange(0, int(END * RATE) + 1) / RATE
    msgs = _joints(ts, times)
    # the clock of the publisher jumps back 50 ms at 4 s (the log times, when it was received, go on)
    jumped = [(t_ns, joint_state(ts, t_ns - (50_000_000 if t_ns >= ns(4.0) else 0), list(JOINTS), m.effort,
                                 m.velocity)) for t_ns, m in msgs]
    streams = {"/joint_states": (JS, jumped), "/cmd_vel": (TWIST, command_messages(ts, WALK_A, WALK_B, END, vx=1.0))}
    bag = write_bag(tmp_path / "jump", kind, streams)
    with pytest.raises(ValidationError, match="header stamps go backwards 1 time") as err:
        compute_energy(bag)
    assert "stamp: receive" in str(err.value) and "3.950000000 s after 3.995000000 s" in str(err.value.problems)
    # by arrival the samples are in order again, and measure the motion
    fmt = LogFormat.model_validate({"ros": {"stamp": "receive"}})
    assert compute_energy(bag, fmt=fmt).work_j == pytest.approx(_expected_work(), rel=2e-4)


def test_backward_stamps_on_the_pose_and_tf_topics_are_refused(tmp_path):
    ts = typestore("mcap")
    t = np.arange(0, 1100) / 100.0
    stamps = [ti - 0.2 if 5.0 <= ti < 5.1 else ti for ti in t]   # ten odometry stamps from a lagging clock
    odom = [(ns(ti), odometry(ts, ns(si), 0.1 * ti, 0.0, 0.0)) for ti, si in zip(t, stamps)]
    streams = {"/odom": ("nav_msgs/msg/Odometry", odom), "/cmd_vel": (TWIST, command_messages(ts, 2, 7, 10.9, vx=1))}
    fmt = LogFormat.model_validate({"ros": {"joint_states": None}, "pose": {"source": "odometry"}})
    with pytest.raises(ValidationError, match=r"/odom: header stamps go backwards 1 time"):
        read_log_data(write_bag(tmp_path / "odom", "mcap", streams), fmt)
    xy, yaw = turn_path(t, 2.0, 7.0, 0.5, 0.0)
    tf = [(ns(ti), tf_message(ts, ns(si), [("odom", "base_link", (x, y, 0.9), yw)]))
          for ti, si, (x, y), yw in zip(t, stamps, xy, yaw)]
    streams = {"/tf": ("tf2_msgs/msg/TFMessage", tf), "/cmd_vel": (TWIST, command_messages(ts, 2, 7, 10.9, wz=0.5))}
    fmt = LogFormat.model_validate({"ros": {"joint_states": None},
                                    "pose": {"source": "tf", "world": "odom", "base": "base_link"}})
    with pytest.raises(ValidationError, match=r"tf odom -> base_link: header stamps go backwards"):
        read_log_data(write_bag(tmp_path / "tf", "mcap", streams), fmt)


def _pose_stamped(ts, t_ns, x, y, yaw=0.0):
    g = ts.types
    H, T = g["std_msgs/msg/Header"], g["builtin_interfaces/msg/Time"]
    pose = g["geometry_msgs/msg/Pose"](position=g["geometry_msgs/msg/Point"](x=x, y=y, z=0.05),
                                       orientation=g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                                                     w=math.cos(yaw / 2)))
    return g[POSE](header=H(stamp=T(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id="world"), pose=pose)


def test_feet_from_per_body_mocap_topics_give_the_drift_of_a_rotation(tmp_path):
    """The base from /odom, the feet from a motion-capture system's rigid bodies (PoseStamped each)."""
    ts = typestore("mcap")
    rate, yaw0, foot_r = 0.9, 0.4, 0.3
    t = np.arange(0, 1101) / 100.0
    xy, yaw = turn_path(t, WALK_A, WALK_B, rate, yaw0)
    odom = [(ns(ti), odometry(ts, ns(ti), x, y, yw)) for ti, (x, y), yw in zip(t, xy, yaw)]
    feet = {}
    for name, sign in (("left_foot", 1), ("right_foot", -1)):
        feet[f"/mocap/{name}/pose"] = (POSE, [(ns(ti), _pose_stamped(ts, ns(ti), x - sign * foot_r * math.sin(yw),
                                                                     y + sign * foot_r * math.cos(yw)))
                                              for ti, (x, y), yw in zip(t, xy, yaw)])
    streams = {"/odom": ("nav_msgs/msg/Odometry", odom), **feet,
               "/cmd_vel": (TWIST, command_messages(ts, WALK_A, WALK_B, 11.0, wz=0.5))}
    bag = write_bag(tmp_path / "feet", "mcap", streams)
    fmt = LogFormat.model_validate({"ros": {"joint_states": None},
                                    "pose": {"source": "odometry", "feet": list(feet)}})
    data = read_log_data(bag, fmt)
    window, _ = data.window(None)
    result = measure_rotation(data.pose, window, 0.6096, settle_after_s=3.0)
    yaw_end = yaw0 + rate * (WALK_B - WALK_A)
    n = np.array([-math.sin(yaw_end), math.cos(yaw_end)])
    slide = np.array((0.08, -0.05))
    expected = max(0.0, max(float(np.hypot(*(slide + s * foot_r * n))) for s in (1, -1)) - 0.3048)
    assert result.values["drift_m"] == pytest.approx(expected, abs=1e-9) and expected > 0.05
    assert "/mocap/left_foot/pose" in result.method


@pytest.mark.parametrize("kind", ["mcap", "sqlite3", "ros1"])
def test_a_truncated_bag_says_how_to_repair_it(tmp_path, kind):
    ts = typestore(kind)
    times = np.arange(0, int(END * RATE) + 1) / RATE
    bag = write_bag(tmp_path / "cut", kind, {"/joint_states": (JS, _joints(ts, times)),
                                             "/cmd_vel": (TWIST, command_messages(ts, WALK_A, WALK_B, END, vx=1.0))})
    storage = bag if kind == "ros1" else next(f for f in bag.iterdir() if f.suffix in (".mcap", ".db3"))
    data = storage.read_bytes()
    storage.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValidationError, match="not a readable") as err:
        read_log_data(bag)
    hint = {"mcap": "mcap recover", "sqlite3": "ros2 bag reindex", "ros1": "rosbag reindex"}[kind]
    assert hint in str(err.value), str(err.value)
