"""ROS 1 bags read chunk by chunk (sawbench.logs.bagros1) give the same messages as rosbags' reader."""
from __future__ import annotations

import math

import pytest

from logs.bagfixtures import JOINTS, command_messages, joint_state, ns, typestore
from sawbench.errors import ValidationError
from sawbench.logs import read_log_data
from sawbench.logs.bagros1 import Ros1Bag

JS, TWIST = "sensor_msgs/msg/JointState", "geometry_msgs/msg/Twist"


def _bag(path, compression=None):
    from rosbags.rosbag1 import Writer

    ts = typestore("ros1")
    w = Writer(path)
    if compression:
        w.set_compression(getattr(Writer.CompressionFormat, compression))
    w.chunk_threshold = 64 * 1024  # many chunks, as a long recording has
    with w:
        js = {pub: w.add_connection("/joint_states", JS, typestore=ts, callerid=pub) for pub in ("/a", "/b")}
        cmd = w.add_connection("/cmd_vel", TWIST, typestore=ts, latching=1)
        rows = [(ns(k / 100), js["/a" if k % 3 else "/b"],
                 joint_state(ts, ns(k / 100), list(JOINTS), [math.sin(k)] * 4, [math.cos(k)] * 4), JS)
                for k in range(3000)]
        rows += [(t, cmd, m, TWIST) for t, m in command_messages(ts, 5, 20, 29.9, vx=1.0)]
        for t, conn, msg, typ in sorted(rows, key=lambda r: r[0]):
            w.write(conn, t, ts.serialize_ros1(msg, typ))
    return path


@pytest.mark.parametrize("compression", [None, "BZ2", "LZ4"])
def test_the_same_messages_as_rosbags_reads(tmp_path, compression):
    from rosbags.highlevel import AnyReader

    path = _bag(tmp_path / "b.bag", compression)
    mine = Ros1Bag(path)
    try:
        with AnyReader([path]) as theirs:
            assert [(c.topic, c.msgtype, c.msgcount, c.ext.callerid) for c in mine.connections] == \
                [(c.topic, c.msgtype, c.msgcount, c.ext.callerid) for c in theirs.connections]
            assert (mine.start_ns, mine.end_ns + 1) == (theirs.start_time, theirs.end_time)  # theirs: exclusive
            assert len(mine._chunks) > 5
            got = [(c.topic, t, raw) for c, t, raw in mine.messages(mine.connections)]
            want = [(c.topic, t, bytes(raw)) for c, t, raw in theirs.messages()]
            assert got == want and len(got) == 3000 + 1496  # 30 s of /cmd_vel at 50 Hz
            c0, t0, raw0 = next(mine.messages([mine.connections[0]]))
            assert mine.deserialize(raw0, c0.msgtype).name == list(JOINTS)
    finally:
        mine.close()


def test_an_unindexed_bag_says_how_to_reindex_it(tmp_path):
    path = _bag(tmp_path / "b.bag")
    data = bytearray(path.read_bytes())
    at = data.index(b"index_pos=") + len(b"index_pos=")
    data[at:at + 8] = bytes(8)  # a recording that never closed the bag: no index
    path.write_bytes(bytes(data))
    with pytest.raises(ValidationError, match=r"has no index.*rosbag reindex"):
        read_log_data(path)
