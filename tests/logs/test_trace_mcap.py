"""A robot's time series as MCAP (ROS 2 messages), read back by sawbench's bag reader and by rosbags."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sawbench.errors import ValidationError
from sawbench.logs import LogFormat, compute_energy, per_joint_work, read_bag
from sawbench.logs.mcap_export import RobotSeries, write_robot_mcap

pytest.importorskip("rosbags")

DT, END = 0.002, 6.0
A, B, W, PHI = 30.0, 4.0, 2 * math.pi, 0.6
YAW = math.pi / 2          # the base faces +y in the world
SPEED = 0.5                # walking along the world's +y: straight ahead


def series() -> RobotSeries:
    """A closed-form walk: two joints, the base moving at SPEED along its heading from 2 s to 5 s."""
    t = np.arange(int(round(END / DT)) + 1) * DT
    n = t.size
    tau = np.column_stack([A * np.sin(W * t), 0.5 * A * np.sin(W * t)])
    omega = np.column_stack([B * np.sin(W * t + PHI), B * np.cos(W * t)])
    walking = (t >= 2.0) & (t < 5.0)
    y = SPEED * np.clip(t - 2.0, 0.0, 3.0)
    base = np.zeros((n, 13))
    base[:, 1], base[:, 2] = y, 0.9
    base[:, 3], base[:, 6] = math.cos(YAW / 2), math.sin(YAW / 2)        # qw, qz
    base[:, 8] = np.where(walking, SPEED, 0.0)                          # world vy
    base[1::2] = np.nan                                                 # every other row: motors only
    position = np.column_stack([0.1 * np.sin(W * t), 0.2 * np.cos(W * t)])
    position[1::2] = np.nan
    command = np.zeros((n, 3))
    command[walking, 0] = SPEED
    push = np.zeros((n, 3))
    push[(t >= 1.0) & (t < 1.2), 0] = 50.0
    contact = np.where(np.isnan(base[:, 2]), np.nan, (np.arange(n) // 50) % 2)
    return RobotSeries(time_s=t, joints=["hip", "knee"], position=position, velocity=omega, effort=tau,
                       base=base, command=command, push=push, contacts={"left": contact})


def messages(path: Path) -> dict[str, list]:
    """Every message of an MCAP file, decoded with rosbags, per topic: (time_ns, message)."""
    from rosbags.rosbag2.storage_mcap import McapReader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    out: dict[str, list] = {}
    reader = McapReader(path)
    reader.open()
    try:
        for conn, t_ns, raw in reader.messages(reader.connections):
            out.setdefault(conn.topic, []).append((t_ns, ts.deserialize_cdr(raw, conn.msgtype)))
    finally:
        reader.close()
    return out


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    s = series()
    return s, write_robot_mcap(s, tmp_path_factory.mktemp("mcap") / "walk.mcap")


def test_energy_and_window_through_the_bag_reader(exported):
    s, path = exported
    result = compute_energy(path, window_s=None, max_gap_factor=None)
    assert result.window_s == pytest.approx((2.0, 5.0), abs=1e-9)     # from /cmd_vel
    inside = (s.time_s >= 2.0) & (s.time_s <= 5.0)
    want = per_joint_work(s.time_s[inside], s.effort[inside], s.velocity[inside]).sum()
    assert result.work_j == pytest.approx(want, rel=1e-12)
    # and against the closed form of the first joint's positive power, ∫ max(τ·ω, 0) dt over 3 periods
    first = compute_energy(path, window_s=(2.0, 5.0), motors=["hip"], max_gap_factor=None).work_j
    # τ·ω = A·B·sin(x)·sin(x + φ) = A·B/2·(cos φ − cos(2x + φ)); positive where cos(2x + φ) < cos φ
    x = np.linspace(0, 2 * math.pi, 2_000_001)
    p = A * B / 2 * (math.cos(PHI) - np.cos(2 * x + PHI))
    closed = 3 * float(np.maximum(p, 0.0).mean()) * 1.0                # mean over a period x 3 s
    assert first == pytest.approx(closed, rel=1e-4)


def test_odometry_is_the_base_pose(exported):
    s, path = exported
    bag = read_bag(path, LogFormat.model_validate({"pose": {"source": "odometry", "topic": "/odom"}}))
    full = np.isfinite(s.base[:, 2])
    assert bag.pose.time_s == pytest.approx(s.time_s[full], abs=1e-9)
    assert bag.pose.xy_m[:, 1] == pytest.approx(s.base[full, 1], abs=1e-12)
    assert np.allclose(bag.pose.yaw_unwrapped, YAW, atol=1e-12)


def test_messages_as_ros_tools_see_them(exported):
    s, path = exported
    msgs = messages(path)
    assert set(msgs) == {"/joint_states", "/odom", "/tf", "/cmd_vel", "/push", "/contact/left"}
    js = msgs["/joint_states"]
    assert len(js) == s.time_s.size and list(js[0][1].name) == ["hip", "knee"]
    assert len(js[0][1].position) == 2 and len(js[1][1].position) == 0     # unknown positions are left out
    stamp = js[3][1].header.stamp
    assert js[3][0] == stamp.sec * 10**9 + stamp.nanosec == round(3 * DT * 1e9)
    # the twist is in the base frame: walking along world +y while facing +y is straight ahead
    k = int(round(3.0 / DT / 2))                       # an odometry sample at 3 s
    t_ns, odom = msgs["/odom"][k]
    assert t_ns == round(3.0 * 1e9) and odom.child_frame_id == "base_link" and odom.header.frame_id == "odom"
    v = odom.twist.twist.linear
    assert (v.x, v.y, v.z) == pytest.approx((SPEED, 0.0, 0.0), abs=1e-12)
    q = odom.pose.pose.orientation
    assert (q.w, q.z) == pytest.approx((math.cos(YAW / 2), math.sin(YAW / 2)))
    tf = msgs["/tf"][k][1].transforms[0]
    assert tf.child_frame_id == "base_link" and tf.transform.translation.y == pytest.approx(SPEED * 1.0)
    pushes = [(t, m.wrench.force.x) for t, m in msgs["/push"]]
    on = [t for t, f in pushes if f == 50.0]
    assert min(on) == round(1.0 * 1e9) and max(on) < round(1.2 * 1e9)
    assert [m.data for _, m in msgs["/contact/left"][:3]] == [False, False, False]
    assert msgs["/contact/left"][25][1].data is True                 # row 50: the second block of 50


def test_folder_output_and_refusals(tmp_path, monkeypatch):
    s = series()
    folder = write_robot_mcap(s, tmp_path / "bag")
    assert (folder / "metadata.yaml").is_file() and len(list(folder.glob("*.mcap"))) == 1
    assert compute_energy(folder, window_s=None, max_gap_factor=None).window_s == pytest.approx((2.0, 5.0))
    # rosbag2 metadata version 8: Humble and Jazzy both read it (Humble reads offered_qos_profiles as
    # a string; version 9 writes a list)
    import yaml

    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 8
    topics = meta["topics_with_message_count"]
    assert {t["topic_metadata"]["name"] for t in topics} >= {"/joint_states", "/odom", "/tf", "/cmd_vel"}
    assert all(isinstance(t["topic_metadata"]["offered_qos_profiles"], str) for t in topics)
    assert meta["storage_identifier"] == "mcap"
    with pytest.raises(ValidationError, match="exists already"):
        write_robot_mcap(s, folder)
    from rosbags.rosbag2 import Writer

    calls = {"n": 0}
    real = Writer.write

    def failing(self, *args):
        calls["n"] += 1
        if calls["n"] > 100:
            raise OSError("disk full")
        return real(self, *args)

    monkeypatch.setattr(Writer, "write", failing)
    with pytest.raises(OSError, match="disk full"):
        write_robot_mcap(s, tmp_path / "broken.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]     # nothing half-written left
