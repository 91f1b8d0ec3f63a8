"""ROS 1 bags, rosbag2 (sqlite3 or MCAP storage) and MCAP files: what sawbench measures from them.

What is read is set by the topic map of the log-format YAML
(:class:`~sawbench.logs.formats.RosSpec`, :class:`~sawbench.logs.formats.PoseSpec`):

- ``sensor_msgs/JointState`` (``joint_states``): effort (τ) and velocity (ω) per joint, the
  motor log of the energy metric (:mod:`sawbench.logs.bagjoints`: one publisher per joint,
  stamps in order);
- ``geometry_msgs/Twist`` or ``TwistStamped`` (``command.topic``): the command window;
- ``nav_msgs/Odometry`` / ``geometry_msgs/PoseStamped`` or ``tf2_msgs/TFMessage`` (``pose``):
  the base's path, and the feet: per-body pose topics (a motion-capture system's rigid
  bodies) with an odometry source, or tf frames (:mod:`sawbench.logs.pose`).

Times are seconds since the bag's start (its first message as recorded), taken from each
message's ``header.stamp`` (default) or from when the recorder received it
(``stamp: receive``; always so for messages without a header). Header stamps that go
backwards in the order the messages were recorded are an error, never re-sorted. Every
message is read into compact arrays (:mod:`sawbench.logs.bagrows`), so a long recording
costs little more memory than its numbers. Opening, and the errors for unreadable or
truncated files: :mod:`sawbench.logs.bagfile`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from .bagfile import (
    POSES,
    TF,
    TWISTS,
    Opened,
    Unreadable,
    backward_error,
    check_topic,
    is_bag,
    missing_topic,
    open_bag,
    resolve_bag,
    stamp_of,
    unreadable,
)
from .bagjoints import dedupe, joint_groups
from .bagrows import Rows
from .formats import LogFormat, PoseSpec, RosSpec
from .measure import yaw_from_quaternion
from .motorlog import STAND, WALK, MotorLog
from .pose import PoseTrack

__all__ = ["BagLog", "is_bag", "read_bag", "resolve_bag"]


@dataclass
class BagLog:
    """The parts of a bag sawbench measures from.

    ``motor_groups``: one :class:`MotorLog` per set of joints sampled at the same times
    (usually one). ``command``: a command-only :class:`MotorLog` (walk/stand per command
    message) or None. ``pose``: the base track, or None. ``notes``: what was dropped or
    assumed while reading (duplicate messages).
    """

    path: Path
    motor_groups: list[MotorLog] = field(default_factory=list)
    command: MotorLog | None = None
    pose: PoseTrack | None = None
    notes: list[str] = field(default_factory=list)
    joint_topic: str | None = None
    pose_description: str | None = None


def _check_order(source: str, what: str, rows: Rows, ros: RosSpec) -> None:
    if rows.backward and ros.stamp == "header":
        raise backward_error(source, what, rows.backward, rows.describe_backward())


def _command(source: str, opened: Opened, ros: RosSpec, notes: list[str]) -> MotorLog | None:
    spec = ros.command
    if spec is None:
        return None
    conns = check_topic(opened, source, spec.topic, TWISTS, "command window")
    if conns is None:
        if spec.required:
            raise missing_topic(source, opened, spec.topic, "command window", "give the window with --window")
        return None
    rows = Rows(1, sum(int(c.msgcount) for c in conns))
    for _, t_ns, raw in opened.messages(conns):
        msg = opened.deserialize(raw, opened.topics[spec.topic][0])
        twist = getattr(msg, "twist", msg)
        moving = max(abs(twist.linear.x), abs(twist.linear.y), abs(twist.angular.z)) > spec.threshold
        rows.add(stamp_of(msg, t_ns, opened.start_ns, ros), (float(moving),))
    if rows.n < 2:
        raise ValidationError(f"{source}: {spec.topic}: {rows.n} command message(s); the window needs at least 2 "
                              "(give it with --window)")
    _check_order(source, spec.topic, rows, ros)
    t, moving = rows.time_s, rows.values[:, 0]
    last = np.ones(t.size, dtype=bool)
    last[:-1] = np.diff(t) > 0  # the latest command at a stamp holds
    if not last.all():
        notes.append(f"{spec.topic}: {int((~last).sum())} command(s) superseded at the same stamp")
    return MotorLog(time_s=t[last], torque_nm=None, velocity_rad_s=None, motor_names=[],
                    command=np.where(moving[last] > 0, WALK, STAND), source=f"{source} {spec.topic}",
                    locate=lambda r: f"command message {r}")


def _pose_rows(source: str, opened: Opened, topic: str, ros: RosSpec, what: str, hint: str) -> tuple[Rows, str]:
    """(t, x, y, z, qx, qy, qz, qw) per message of an Odometry or PoseStamped topic, and its type."""
    conns = check_topic(opened, source, topic, POSES, what)
    if conns is None:
        raise missing_topic(source, opened, topic, what, hint)
    msgtype = opened.topics[topic][0]
    rows = Rows(7, sum(int(c.msgcount) for c in conns))
    for _, t_ns, raw in opened.messages(conns):
        msg = opened.deserialize(raw, msgtype)
        pose = msg.pose.pose if hasattr(msg.pose, "pose") else msg.pose
        p, q = pose.position, pose.orientation
        rows.add(stamp_of(msg, t_ns, opened.start_ns, ros), (p.x, p.y, p.z, q.x, q.y, q.z, q.w))
    if rows.n < 2:
        raise ValidationError(f"{source}: {topic}: {rows.n} pose message(s); at least 2 are needed")
    _check_order(source, topic, rows, ros)
    return rows, msgtype.replace("/msg/", "/")


def _pose_from_topic(source: str, opened: Opened, spec: PoseSpec, ros: RosSpec, notes: list[str]) -> PoseTrack:
    rows, msgtype = _pose_rows(source, opened, spec.topic, ros, "base pose", "set pose.topic in the log format")
    t, v = dedupe(source, spec.topic, rows.time_s, rows.values, notes)
    yaw = yaw_from_quaternion(v[:, 3], v[:, 4], v[:, 5], v[:, 6])
    feet_at = None
    if spec.feet:  # per-body topics, e.g. a motion-capture system's rigid bodies
        feet = {}
        for topic in spec.feet:
            frows, _ = _pose_rows(source, opened, topic, ros, "foot pose",
                                  "pose.feet lists the feet's pose topics (PoseStamped or Odometry)")
            feet[topic] = dedupe(source, topic, frows.time_s, frows.values[:, :3], notes)

        def feet_at(at: float) -> dict[str, np.ndarray]:
            out = {}
            for topic, (ft, fp) in feet.items():
                if at < ft[0] or at > ft[-1]:
                    raise ValidationError(f"{source}: {topic} is known from {ft[0]:g} to {ft[-1]:g} s, not at {at:g} s")
                out[topic] = np.array([np.interp(at, ft, fp[:, k]) for k in range(3)])
            return out
    return PoseTrack(t, v[:, :2].copy(), yaw, f"{source} {spec.topic}", f"{spec.topic} ({msgtype})", feet_at,
                     list(spec.feet))


def _pose_from_tf(source: str, opened: Opened, spec: PoseSpec, ros: RosSpec, notes: list[str]) -> PoseTrack:
    from .frames import FrameTree

    tree = FrameTree(source)
    found = False
    for topic in spec.tf_topics:
        conns = check_topic(opened, source, topic, TF, "tf pose")
        if conns is None:
            continue
        found = True
        static = topic.endswith("_static")
        for _, t_ns, raw in opened.messages(conns):
            msg = opened.deserialize(raw, opened.topics[topic][0])
            for tr in msg.transforms:
                st = tr.header.stamp
                t = ((int(st.sec) * 1_000_000_000 + int(st.nanosec) - opened.start_ns) * 1e-9
                     if ros.stamp == "header" else (t_ns - opened.start_ns) * 1e-9)
                a, r = tr.transform.translation, tr.transform.rotation
                tree.add(tr.header.frame_id, tr.child_frame_id, t, (a.x, a.y, a.z), (r.x, r.y, r.z, r.w), static)
    if not found:
        raise missing_topic(source, opened, spec.tf_topics[0], "tf frames", "set pose.tf_topics in the log format")
    if ros.stamp == "header":
        for child, (parent, count, examples) in tree.backward().items():
            raise backward_error(source, f"tf {parent} -> {child}", count, examples)
    notes.extend(tree.finish())
    times = tree.sample_times(spec.base, spec.world)
    xyz, quat = tree.pose(spec.base, spec.world, times)
    yaw = yaw_from_quaternion(quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3])
    feet_at = None
    if spec.feet:
        for foot in spec.feet:
            tree.chain(foot, spec.world)  # unknown frames fail now, not at the end

        def feet_at(t: float) -> dict[str, np.ndarray]:
            return {foot: tree.pose(foot, spec.world, np.array([t]))[0][0] for foot in spec.feet}
    return PoseTrack(times, xyz[:, :2], yaw, f"{source} tf", f"tf frame {spec.base!r} in {spec.world!r}",
                     feet_at, list(spec.feet))


def _walk_of(command: MotorLog | None) -> tuple[float, float] | None:
    """The command's one walk, or None when it has none (the window must then be given)."""
    try:
        return command.walking_window() if command is not None else None
    except ValidationError:
        return None


def read_bag(path: str | Path, fmt: LogFormat | None = None, *, need_joints: bool = True,
             joints: bool = True, window_s: tuple[float, float] | str | None = None) -> BagLog:
    """Read the topics of ``fmt``'s topic map from a ROS 1 bag, a rosbag2 file or folder, or an MCAP file.

    ``need_joints``: a missing joint-states topic is an error (else the log has no motor
    part); ``joints=False`` does not read the joint states at all (a rotation needs none).
    ``window_s``: the window the energy will be measured over, (start, end) or ``"command"``
    (the command topic's walk, read first); only the joint samples it needs are kept, so a
    long recording costs the memory of the walk. Any problem with the file (not a bag,
    truncated, corrupt messages, a topic of the wrong type, stamps going backwards) is a
    :class:`ValidationError` naming the file.
    """
    fmt = fmt or LogFormat()
    given = Path(path)
    if not given.exists():
        raise ValidationError(f"{given}: no such file or folder")
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise ValidationError(f"{given}: reading bags and MCAP files needs the rosbags library: "
                              "pip install 'sawbench[ros]'") from None
    file = resolve_bag(given)
    source = str(given)
    ros = fmt.ros
    out = BagLog(path=file, joint_topic=ros.joint_states)
    try:
        with open_bag(file) as opened:
            out.command = _command(source, opened, ros, out.notes)
            if ros.joint_states is not None and joints:
                keep = _walk_of(out.command) if window_s == "command" else window_s
                out.motor_groups = joint_groups(source, opened, ros, out.notes,
                                                tuple(keep) if keep is not None else None)
                if not out.motor_groups and need_joints:
                    raise missing_topic(source, opened, ros.joint_states, "joint states (energy)",
                                        "set ros.joint_states in the log format (or `joint_states: null` to store "
                                        "a walk without its energy)")
            if fmt.pose is not None:
                if fmt.pose.source == "odometry":
                    out.pose = _pose_from_topic(source, opened, fmt.pose, ros, out.notes)
                elif fmt.pose.source == "tf":
                    out.pose = _pose_from_tf(source, opened, fmt.pose, ros, out.notes)
                else:
                    raise ValidationError(f"{source}: pose source 'mocap' is a CSV file, not a bag topic; "
                                          "use odometry or tf for a bag")
    except Unreadable as exc:
        raise unreadable(source, file, str(exc)) from None
    for group in out.motor_groups:
        group.files = [file]
    return out
