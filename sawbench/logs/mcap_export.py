"""A robot's time series written as MCAP with standard ROS 2 messages (Foxglove, ``ros2 bag``).

Written with the rosbag2 writer of the ``rosbags`` library (storage MCAP; the ``ros``
extra), the library :mod:`sawbench.logs.rosbag` reads bags with, so each file carries
its own message definitions and needs no ROS installation to write or read. Topics:

| topic | type | when |
|---|---|---|
| ``/joint_states`` | ``sensor_msgs/msg/JointState`` | every sample (``position`` empty where unknown) |
| ``/odom`` | ``nav_msgs/msg/Odometry`` | samples with the base state; twist in the base frame |
| ``/tf`` | ``tf2_msgs/msg/TFMessage`` | the same samples: ``odom`` → ``base_link`` |
| ``/cmd_vel`` | ``geometry_msgs/msg/Twist`` | samples with the base state, and every command change |
| ``/push`` | ``geometry_msgs/msg/WrenchStamped`` | as ``/cmd_vel``: the external push force, world frame |
| ``/contact/<foot>`` | ``std_msgs/msg/Bool`` | samples with the base state |

Message times (log time and ``header.stamp``) are ``start_ns`` plus the sample's time,
so sawbench's bag reader gives back the series' own seconds.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ValidationError

ODOM_FRAME, BASE_FRAME = "odom", "base_link"


@dataclass
class RobotSeries:
    """What to export, sampled at ``time_s`` (n,) seconds.

    ``position``/``velocity``/``effort``: (n, joints), NaN positions where unknown.
    ``base``: (n, 13) rows of x, y, z, qw, qx, qy, qz, world linear velocity (3) and
    world angular velocity (3), NaN where the base state is unknown. ``command``: (n, 3)
    vx, vy, yaw rate; ``push``: (n, 3) force in N; ``contacts``: foot -> (n,) 1/0/NaN.
    Every value holds from its sample's time to the next.
    """

    time_s: np.ndarray
    joints: list[str]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    base: np.ndarray | None = None
    command: np.ndarray | None = None
    push: np.ndarray | None = None
    contacts: dict[str, np.ndarray] = field(default_factory=dict)


def _quat_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _changed(values: np.ndarray) -> np.ndarray:
    """Mask of the rows whose values differ from the previous row (the first row included)."""
    out = np.ones(len(values), dtype=bool)
    out[1:] = np.any(values[1:] != values[:-1], axis=1)
    return out


def write_robot_mcap(series: RobotSeries, out: str | Path, start_ns: int = 0) -> Path:
    """Write ``series`` to ``out``: a ``.mcap`` file, or else a rosbag2 folder (``metadata.yaml`` + MCAP).

    The file (or folder) appears only when complete: it is written under a temporary
    name next to ``out`` and renamed. An existing ``out`` is an error.
    """
    try:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ValidationError("writing MCAP needs the rosbags library: pip install 'sawbench[ros]'") from None
    out = Path(out)
    if out.exists():
        raise ValidationError(f"{out} exists already; choose another name or remove it")
    t = np.asarray(series.time_s, dtype=float)
    if t.ndim != 1 or t.size < 1 or np.any(np.diff(t) <= 0):
        raise ValidationError("MCAP export: time_s must be a non-empty, strictly increasing 1-D array")
    ts = get_typestore(Stores.ROS2_HUMBLE)
    g = ts.types
    stamps = start_ns + np.round(t * 1e9).astype(np.int64)
    if np.any(np.diff(stamps) <= 0):
        raise ValidationError("MCAP export: two samples fall within one nanosecond")

    def header(k: int, frame: str):
        s = int(stamps[k])
        return g["std_msgs/msg/Header"](stamp=g["builtin_interfaces/msg/Time"](sec=s // 10**9, nanosec=s % 10**9),
                                        frame_id=frame)

    def vec(v) -> object:
        return g["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    base = series.base
    state_rows = np.isfinite(base[:, 2]) if base is not None else np.zeros(t.size, dtype=bool)
    command_rows = state_rows | (_changed(series.command) if series.command is not None else False)
    push_rows = state_rows | (_changed(series.push) if series.push is not None else False)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp_root = Path(tempfile.mkdtemp(prefix=".tmp-mcap-", dir=out.parent))
    bag_dir = tmp_root / "bag"
    try:
        # rosbag2 metadata version 8: offered_qos_profiles as a YAML string, which Humble reads (it takes
        # version 9's list for a string and fails) and Jazzy reads as well
        with Writer(bag_dir, version=8, storage_plugin=StoragePlugin.MCAP) as w:
            conn = {name: w.add_connection(name, typ, typestore=ts) for name, typ in (
                ("/joint_states", "sensor_msgs/msg/JointState"), ("/odom", "nav_msgs/msg/Odometry"),
                ("/tf", "tf2_msgs/msg/TFMessage"), ("/cmd_vel", "geometry_msgs/msg/Twist"),
                ("/push", "geometry_msgs/msg/WrenchStamped"))}
            for foot in series.contacts:
                conn[f"/contact/{foot}"] = w.add_connection(f"/contact/{foot}", "std_msgs/msg/Bool", typestore=ts)

            def put(topic: str, k: int, msg, typ: str) -> None:
                w.write(conn[topic], int(stamps[k]), ts.serialize_cdr(msg, typ))

            names = list(series.joints)
            for k in range(t.size):
                pos = np.asarray(series.position[k], dtype=float)
                js = g["sensor_msgs/msg/JointState"](
                    header=header(k, ""), name=names,
                    position=pos if np.all(np.isfinite(pos)) else np.zeros(0),
                    velocity=np.asarray(series.velocity[k], dtype=float),
                    effort=np.asarray(series.effort[k], dtype=float))
                put("/joint_states", k, js, "sensor_msgs/msg/JointState")
                if state_rows[k]:
                    b = base[k].astype(float)
                    rot = _quat_matrix(*b[3:7])
                    position = g["geometry_msgs/msg/Point"](x=b[0], y=b[1], z=b[2])
                    orientation = g["geometry_msgs/msg/Quaternion"](x=b[4], y=b[5], z=b[6], w=b[3])
                    twist = g["geometry_msgs/msg/Twist"](linear=vec(rot.T @ b[7:10]), angular=vec(rot.T @ b[10:13]))
                    odom = g["nav_msgs/msg/Odometry"](
                        header=header(k, ODOM_FRAME), child_frame_id=BASE_FRAME,
                        pose=g["geometry_msgs/msg/PoseWithCovariance"](
                            pose=g["geometry_msgs/msg/Pose"](position=position, orientation=orientation),
                            covariance=np.zeros(36)),
                        twist=g["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))
                    put("/odom", k, odom, "nav_msgs/msg/Odometry")
                    tf = g["geometry_msgs/msg/TransformStamped"](
                        header=header(k, ODOM_FRAME), child_frame_id=BASE_FRAME,
                        transform=g["geometry_msgs/msg/Transform"](translation=vec(b[0:3]), rotation=orientation))
                    put("/tf", k, g["tf2_msgs/msg/TFMessage"](transforms=[tf]), "tf2_msgs/msg/TFMessage")
                    for foot, values in series.contacts.items():
                        put(f"/contact/{foot}", k, g["std_msgs/msg/Bool"](data=bool(values[k] > 0.5)),
                            "std_msgs/msg/Bool")
                if series.command is not None and command_rows[k]:
                    c = series.command[k]
                    put("/cmd_vel", k, g["geometry_msgs/msg/Twist"](linear=vec((c[0], c[1], 0.0)),
                                                                     angular=vec((0.0, 0.0, c[2]))),
                        "geometry_msgs/msg/Twist")
                if series.push is not None and push_rows[k]:
                    wrench = g["geometry_msgs/msg/Wrench"](force=vec(series.push[k]), torque=vec((0.0, 0.0, 0.0)))
                    put("/push", k, g["geometry_msgs/msg/WrenchStamped"](header=header(k, ODOM_FRAME), wrench=wrench),
                        "geometry_msgs/msg/WrenchStamped")
        if out.name.lower().endswith(".mcap"):
            (storage,) = sorted(bag_dir.glob("*.mcap"))
            os.replace(storage, out)
        else:
            os.replace(bag_dir, out)
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    return out
