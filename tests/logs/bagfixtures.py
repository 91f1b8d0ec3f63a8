"""Real bags (ROS 2 sqlite3, ROS 2 MCAP, ROS 1) written with ``rosbags``, of closed-form motions.

The motions are chosen so that every expected value has a formula:

- joints: τ_j = A sin(w t), ω_j = B sin(w t + φ_j); positive work over whole periods is
  :func:`positive_work`;
- a straight walk: the base moves at ``v`` along its heading ψ0 (plus ``u`` to its left)
  from ``a`` to ``b``, then at half speed for ``coast`` s, then stands;
- a turn: the yaw grows at ``rate`` from ``a`` to ``b`` while the base slides by ``slide``;
  the feet sit on circles of radius ``foot_r`` around the base.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

T0_NS = 1_700_000_000 * 1_000_000_000  # the bag starts at this epoch time
KINDS = ("sqlite3", "mcap", "ros1")


def positive_work(a: float, b: float, phi: float, seconds: float, w: float) -> float:
    """∫ max(p, 0) dt of p = a b sin(wt) sin(wt + φ) over ``seconds`` (whole periods of sin(wt)).

    p = (ab/2)[cos φ − cos(2wt + φ)] is positive where cos(2wt + φ) < cos φ, i.e. for
    u = 2wt + φ in (φ, 2π − φ) per cycle of u; each cycle of u (length π/w in t) gives
    (ab/2)/(2w)·[(2π − 2φ)cos φ + 2 sin φ].
    """
    per_u_cycle = (a * b / 2) / (2 * w) * ((2 * np.pi - 2 * phi) * np.cos(phi) + 2 * np.sin(phi))
    return per_u_cycle * seconds * w / np.pi


def typestore(kind: str):
    from rosbags.typesys import Stores, get_typestore

    if kind != "ros1":
        return get_typestore(Stores.ROS2_HUMBLE)
    from rosbags.typesys import get_types_from_msg

    ts = get_typestore(Stores.ROS1_NOETIC)
    # noetic's store has no tf2_msgs; TFMessage is one line on top of geometry_msgs
    ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    return ts


def _header(ts, t_ns: int, frame: str = ""):
    H, T = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    kw = {"stamp": T(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000), "frame_id": frame}
    if "seq" in H.__dataclass_fields__:
        kw["seq"] = 0
    return H(**kw)


def joint_state(ts, t_ns: int, names, effort, velocity, position=None):
    JS = ts.types["sensor_msgs/msg/JointState"]
    pos = np.zeros(len(names)) if position is None else np.asarray(position, float)
    return JS(header=_header(ts, t_ns), name=list(names), position=pos, velocity=np.asarray(velocity, float),
              effort=np.asarray(effort, float))


def twist(ts, vx: float = 0.0, vy: float = 0.0, wz: float = 0.0):
    V, Tw = ts.types["geometry_msgs/msg/Vector3"], ts.types["geometry_msgs/msg/Twist"]
    return Tw(linear=V(x=vx, y=vy, z=0.0), angular=V(x=0.0, y=0.0, z=wz))


def _quat(ts, yaw: float):
    return ts.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def odometry(ts, t_ns: int, x: float, y: float, yaw: float):
    g = ts.types
    pose = g["geometry_msgs/msg/PoseWithCovariance"](
        pose=g["geometry_msgs/msg/Pose"](position=g["geometry_msgs/msg/Point"](x=x, y=y, z=0.9),
                                         orientation=_quat(ts, yaw)), covariance=np.zeros(36))
    tw = g["geometry_msgs/msg/TwistWithCovariance"](twist=twist(ts), covariance=np.zeros(36))
    return g["nav_msgs/msg/Odometry"](header=_header(ts, t_ns, "odom"), child_frame_id="base_link", pose=pose,
                                      twist=tw)


def tf_message(ts, t_ns: int, transforms):
    """``transforms``: (parent, child, (x, y, z), yaw) tuples."""
    g = ts.types
    items = [g["geometry_msgs/msg/TransformStamped"](
        header=_header(ts, t_ns, parent), child_frame_id=child,
        transform=g["geometry_msgs/msg/Transform"](translation=g["geometry_msgs/msg/Vector3"](x=p[0], y=p[1], z=p[2]),
                                                   rotation=_quat(ts, yaw)))
        for parent, child, p, yaw in transforms]
    return g["tf2_msgs/msg/TFMessage"](transforms=items)


def write_bag(path: Path, kind: str, streams: dict[str, tuple[str, list]]) -> Path:
    """Write ``{topic: (msgtype, [(t_ns, message), ...])}`` as a bag of ``kind``; return what to give ``--log``.

    ``sqlite3`` and ``mcap`` write a rosbag2 folder (its path is returned); ``ros1`` a ``.bag`` file.
    """
    ts = typestore(kind)
    rows = sorted(((t, topic, msg) for topic, (_, msgs) in streams.items() for t, msg in msgs), key=lambda r: r[0])
    if kind == "ros1":
        from rosbags.rosbag1 import Writer

        path = path.with_suffix(".bag")
        with Writer(path) as w:
            conns = {topic: w.add_connection(topic, typ, typestore=ts) for topic, (typ, _) in streams.items()}
            for t, topic, msg in rows:
                w.write(conns[topic], t, ts.serialize_ros1(msg, streams[topic][0]))
        return path
    from rosbags.rosbag2 import StoragePlugin, Writer

    plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {topic: w.add_connection(topic, typ, typestore=ts) for topic, (typ, _) in streams.items()}
        for t, topic, msg in rows:
            w.write(conns[topic], t, ts.serialize_cdr(msg, streams[topic][0]))
    return path


def ns(t_s: float) -> int:
    """Bag time of ``t_s`` seconds after the bag's start."""
    return T0_NS + int(round(t_s * 1e9))


# ---------------------------------------------------------------------------------------
# The motions
# ---------------------------------------------------------------------------------------

JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")
A, B, W = 30.0, 4.0, 2 * math.pi
PHIS = (0.6, 0.3, 0.9, 1.2)


def joint_values(t: float):
    """(effort, velocity) of every joint at ``t``."""
    return ([A * math.sin(W * t) for _ in JOINTS], [B * math.sin(W * t + phi) for phi in PHIS])


def command_messages(ts, a: float, b: float, end: float, rate_hz: float = 50.0, vx=0.0, vy=0.0, wz=0.0):
    """/cmd_vel: zero before ``a``, (vx, vy, wz) in [a, b), zero from ``b`` to ``end``."""
    n = int(round(end * rate_hz))
    out = []
    for k in range(n + 1):
        t = k / rate_hz
        moving = a <= t < b - 1e-9
        out.append((ns(t), twist(ts, vx if moving else 0.0, vy if moving else 0.0, wz if moving else 0.0)))
    return out


def walk_path(t: np.ndarray, a: float, b: float, v: float, u: float, yaw0: float, coast: float = 0.4,
              start=(1.0, -2.0)):
    """Base (x, y) of the straight walk: v forward and u to the left in [a, b], v/2 and u/2 for ``coast`` s."""
    s_fwd = v * (np.clip(t, a, b) - a) + 0.5 * v * (np.clip(t, b, b + coast) - b)
    s_left = u * (np.clip(t, a, b) - a) + 0.5 * u * (np.clip(t, b, b + coast) - b)
    c, s = math.cos(yaw0), math.sin(yaw0)
    return np.column_stack([start[0] + c * s_fwd - s * s_left, start[1] + s * s_fwd + c * s_left])


def turn_path(t: np.ndarray, a: float, b: float, rate: float, yaw0: float, slide=(0.08, -0.05), start=(0.5, 0.5)):
    """(base xy (n, 2), yaw (n,)): yaw grows at ``rate`` in [a, b] while the base slides linearly by ``slide``."""
    f = (np.clip(t, a, b) - a) / (b - a)
    xy = np.column_stack([start[0] + f * slide[0], start[1] + f * slide[1]])
    return xy, yaw0 + rate * (np.clip(t, a, b) - a)
