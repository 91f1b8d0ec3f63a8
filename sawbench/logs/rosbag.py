"""ROS 1 bags, rosbag2 (sqlite3 or MCAP storage) and MCAP files, read with the ``rosbags`` library.

``rosbags`` is a maintained, pure-Python reader and writer of all three formats that
needs no ROS installation; the message definitions come from the file itself (MCAP,
recent sqlite3 bags and ROS 1 bags embed them; older sqlite3 bags fall back to the
standard ROS 2 types). What is read is set by the topic map of the log-format YAML
(:class:`~sawbench.logs.formats.RosSpec`, :class:`~sawbench.logs.formats.PoseSpec`):

- ``sensor_msgs/JointState`` (``joint_states``): effort (τ) and velocity (ω) per joint,
  the motor log of the energy metric. Joints may come in separate messages (several
  publishers on one topic, or a joint missing from some messages): each joint keeps its
  own samples, joints sampled at the same times form one :class:`MotorLog`, and every
  group is integrated by the same code as a CSV log.
- ``geometry_msgs/Twist`` or ``TwistStamped`` (``command.topic``): the command window.
- ``nav_msgs/Odometry`` / ``geometry_msgs/PoseStamped`` or ``tf2_msgs/TFMessage`` (``pose``):
  the base's path and the feet (:mod:`sawbench.logs.pose`).

Times are seconds since the bag's start (its first message as recorded), taken from each
message's ``header.stamp`` (default) or from when the recorder received it
(``stamp: receive``; always so for messages without a header).
"""
from __future__ import annotations

import fnmatch
import struct
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import ValidationError
from .formats import LogFormat, PoseSpec, RosSpec
from .measure import yaw_from_quaternion
from .motorlog import STAND, WALK, MotorLog, close_matches
from .pose import PoseTrack

BAG_SUFFIXES = (".bag", ".mcap", ".db3")
JOINT_STATE = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
TWISTS = ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped", "geometry_msgs/Twist",
          "geometry_msgs/TwistStamped")
POSES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped",
         "nav_msgs/Odometry", "geometry_msgs/PoseStamped", "geometry_msgs/PoseWithCovarianceStamped")
TF = ("tf2_msgs/msg/TFMessage", "tf2_msgs/TFMessage")


def is_bag(path: str | Path) -> bool:
    """True for a ``.bag``, ``.mcap`` or ``.db3`` file, or a rosbag2 folder (one with ``metadata.yaml``)."""
    p = Path(path)
    return p.name.lower().endswith(BAG_SUFFIXES) or (p.is_dir() and (p / "metadata.yaml").is_file())


def resolve_bag(path: str | Path) -> Path:
    """The file a bag's data lives in: the file itself, or the one storage file of a rosbag2 folder.

    A rosbag2 folder holds ``metadata.yaml`` and its storage files; each ``.mcap`` or
    ``.db3`` file carries its own message definitions, so sawbench reads, hashes and
    keeps the storage file. A folder split into several files is refused (give each file).
    """
    p = Path(path)
    if not p.is_dir():
        return p
    files = sorted(f for f in p.iterdir() if f.is_file() and f.name.lower().endswith((".mcap", ".db3")))
    if not files:
        raise ValidationError(f"{p}: a rosbag2 folder without a .mcap or .db3 storage file")
    if len(files) > 1:
        raise ValidationError(f"{p}: the bag is split into {len(files)} storage files "
                              f"({', '.join(f.name for f in files[:4])}{', ...' if len(files) > 4 else ''}); "
                              "record one file per trial, or give the file that holds the trial")
    return files[0]


# ---------------------------------------------------------------------------------------
# Opening a bag
# ---------------------------------------------------------------------------------------

def _reader_errors() -> tuple[type[BaseException], ...]:
    """What the library raises on a bad file: its own errors, and on a corrupt payload whatever
    the generated deserialiser hits (a short buffer, a bad length or string)."""
    import apsw
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError
    from rosbags.typesys import TypesysError

    return (AnyReaderError, Reader1Error, Reader2Error, SerdeError, TypesysError, apsw.Error, OSError,
            struct.error, ValueError, IndexError, KeyError, UnicodeDecodeError, AssertionError, EOFError)


@dataclass
class _Opened:
    """An open bag: its topics (name -> (message type, connections)), its start, and readers."""

    topics: dict[str, tuple[str, list]]
    start_ns: int
    messages: object     # callable(connections) -> iterator of (connection, time_ns, raw)
    deserialize: object  # callable(raw, msgtype) -> message


def _typestore_from(connections):
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    typs: dict = {}
    for c in connections:
        if c.msgdef.format == MessageDefinitionFormat.MSG:
            typs.update(get_types_from_msg(c.msgdef.data, c.msgtype))
        elif c.msgdef.format == MessageDefinitionFormat.IDL:
            sep = "=" * 80 + "\n"
            parts = c.msgdef.data.split(sep)[1:] if c.msgdef.data.startswith(f"{sep}IDL: ") else [c.msgdef.data]
            for part in parts:
                typs.update(get_types_from_idl(part.split("\n", 1)[1] if part.startswith("IDL: ") else part))
    if not typs:  # an old sqlite3 bag without definitions: the standard ROS 2 types
        return get_typestore(Stores.LATEST)
    store = get_typestore(Stores.EMPTY)
    store.register(typs)
    return store


class _Unreadable(Exception):
    """The bag library could not read the file (wraps its error, whatever its type)."""


def _guarded(fn):
    """``fn`` with the bag library's errors turned into :class:`_Unreadable`."""
    errors = _reader_errors()

    def call(*args):
        try:
            return fn(*args)
        except errors as exc:
            raise _Unreadable(" ".join(str(a) for a in exc.args) or type(exc).__name__) from None
    return call


def _guarded_messages(messages):
    errors = _reader_errors()

    def iterate(conns):
        try:
            yield from messages(conns)
        except errors as exc:
            raise _Unreadable(" ".join(str(a) for a in exc.args) or type(exc).__name__) from None
    return iterate


def _index(connections) -> dict[str, tuple[str, list]]:
    topics: dict[str, tuple[str, list]] = {}
    for c in connections:
        topics.setdefault(c.topic, (c.msgtype, []))[1].append(c)
    return topics


@contextmanager
def _open(path: Path) -> Iterator[_Opened]:
    """Open a ``.bag``, ``.mcap`` or ``.db3`` file; every library error becomes :class:`_Unreadable`."""
    name = path.name.lower()
    if name.endswith(".bag"):
        from rosbags.highlevel import AnyReader

        def start():
            r = AnyReader([path])
            r.open()
            return r
        reader = _guarded(start)()
        try:
            yield _Opened(_index(reader.connections), int(reader.start_time),
                          _guarded_messages(lambda conns: reader.messages(connections=conns)),
                          _guarded(reader.deserialize))
        finally:
            reader.close()
        return
    if name.endswith(".mcap"):
        from rosbags.rosbag2.storage_mcap import McapReader as Storage
    else:
        from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader as Storage

    def start():
        st = Storage(path)
        st.open()
        return st, _typestore_from(st.connections)
    storage, store = _guarded(start)()
    try:
        yield _Opened(_index(storage.connections), int(storage.metadata.start_time),
                      _guarded_messages(storage.messages), _guarded(store.deserialize_cdr))
    finally:
        storage.close()


# ---------------------------------------------------------------------------------------
# What a bag holds for sawbench
# ---------------------------------------------------------------------------------------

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


def _stamp(msg, t_ns: int, start_ns: int, ros: RosSpec) -> float:
    header = getattr(msg, "header", None)
    if ros.stamp == "header" and header is not None:
        st = header.stamp
        return ((int(st.sec) * 1_000_000_000 + int(st.nanosec)) - start_ns) * 1e-9
    return (t_ns - start_ns) * 1e-9


def _check_topic(opened: _Opened, source: str, topic: str, types: tuple[str, ...], what: str) -> list | None:
    if topic not in opened.topics:
        return None
    msgtype, conns = opened.topics[topic]
    if msgtype not in types:
        raise ValidationError(f"{source}: topic {topic} has type {msgtype}; the {what} needs "
                              f"{' or '.join(sorted({t.replace('/msg/', '/') for t in types}))}")
    return conns


def _missing_topic(source: str, opened: _Opened, topic: str, what: str, hint: str) -> ValidationError:
    have = sorted(opened.topics)
    return ValidationError(f"{source}: no topic {topic} for the {what}{close_matches(topic, have)}; the bag has: "
                           + (", ".join(f"{t} ({opened.topics[t][0]})" for t in have[:12]) or "no topics")
                           + f"; {hint}")


def _dedupe(source: str, what: str, t: np.ndarray, values: np.ndarray, notes: list[str]
            ) -> tuple[np.ndarray, np.ndarray]:
    """Sort by time; drop repeated samples with equal values; refuse equal times with different values."""
    order = np.argsort(t, kind="stable")
    t, values = t[order], values[order]
    same_t = np.flatnonzero(np.diff(t) == 0) + 1
    if same_t.size:
        differ = [i for i in same_t if not np.array_equal(values[i], values[i - 1], equal_nan=True)]
        if differ:
            raise ValidationError(
                f"{source}: {what}: {len(differ)} message(s) carry the same stamp as the previous one with different "
                "values (two publishers on one topic with one clock?); set stamp: receive to order them by arrival",
                [f"t = {t[i]:.9f} s: {values[i - 1].tolist()} then {values[i].tolist()}" for i in differ[:5]])
        keep = np.ones(t.size, dtype=bool)
        keep[same_t] = False
        notes.append(f"{what}: {same_t.size} repeated message(s) with the same stamp and values dropped")
        t, values = t[keep], values[keep]
    return t, values


def _joint_groups(source: str, opened: _Opened, ros: RosSpec, notes: list[str]) -> list[MotorLog]:
    topic = ros.joint_states
    conns = _check_topic(opened, source, topic, JOINT_STATE, "energy")
    if conns is None:
        return []
    # Messages by their list of joint names (usually one list): times, efforts, velocities.
    by_names: dict[tuple[str, ...], tuple[list, list, list]] = {}
    for _, t_ns, raw in opened.messages(conns):
        msg = opened.deserialize(raw, opened.topics[topic][0])
        t = _stamp(msg, t_ns, opened.start_ns, ros)
        names, eff, vel = tuple(msg.name), msg.effort, msg.velocity
        for arr, label in ((eff, "effort"), (vel, "velocity")):
            if len(arr) and len(arr) != len(names):
                raise ValidationError(f"{source}: {topic}: the message at t = {t:.6f} s names {len(names)} joints "
                                      f"but has {len(arr)} {label} values")
        if not (len(eff) and len(vel)):
            continue  # a position-only message: no power in it
        times, efforts, velocities = by_names.setdefault(names, ([], [], []))
        times.append(t)
        efforts.append(eff)
        velocities.append(vel)
    samples: dict[str, list[np.ndarray]] = {}   # joint -> blocks of rows (t, τ, ω)
    for names, (times, efforts, velocities) in by_names.items():
        t = np.asarray(times, dtype=float)
        tau = np.asarray(efforts, dtype=float) * ros.effort.scale_to_si
        omega = np.asarray(velocities, dtype=float) * ros.velocity_scale_to_si
        for j, name in enumerate(names):
            samples.setdefault(name, []).append(np.column_stack([t, tau[:, j], omega[:, j]]))
    if not samples:
        raise ValidationError(f"{source}: {topic}: no message carries both effort and velocity")
    joints = list(samples)
    if ros.joints is not None:
        chosen = [j for j in joints if any(fnmatch.fnmatchcase(j, pat) for pat in ros.joints)]
        absent = [pat for pat in ros.joints if not any(fnmatch.fnmatchcase(j, pat) for j in joints)]
        if absent:
            raise ValidationError(f"{source}: {topic}: no joint matches {', '.join(absent)}; the joints with effort "
                                  f"and velocity are: {', '.join(joints)}",
                                  [f"{pat}: not in the bag{close_matches(pat, joints)}" for pat in absent])
        joints = chosen
    groups: dict[bytes, list[tuple[str, np.ndarray, np.ndarray]]] = {}
    for name in joints:
        arr = np.concatenate(samples[name])
        t, values = _dedupe(source, f"{topic} joint {name}", arr[:, 0], arr[:, 1:], notes)
        groups.setdefault(t.tobytes(), []).append((name, t, values))
    out = []
    for members in groups.values():
        t = members[0][1]
        names = [m[0] for m in members]
        out.append(MotorLog(
            time_s=t, torque_nm=np.column_stack([m[2][:, 0] for m in members]),
            velocity_rad_s=np.column_stack([m[2][:, 1] for m in members]), motor_names=names,
            source=f"{source} {topic}", files=[], locate=lambda r: f"sample {r} of the joints {', '.join(names)}",
            columns={**{f"{n}.torque_nm": f"{n} effort" for n in names},
                     **{f"{n}.velocity_rad_s": f"{n} velocity" for n in names}}))
    if len(out) > 1:
        notes.append(f"{topic}: joints sampled at {len(out)} different sets of times; each set is integrated on "
                     "its own samples")
    return out


def _command(source: str, opened: _Opened, ros: RosSpec, notes: list[str]) -> MotorLog | None:
    spec = ros.command
    if spec is None:
        return None
    conns = _check_topic(opened, source, spec.topic, TWISTS, "command window")
    if conns is None:
        if spec.required:
            raise _missing_topic(source, opened, spec.topic, "command window", "give the window with --window")
        return None
    rows = []
    for _, t_ns, raw in opened.messages(conns):
        msg = opened.deserialize(raw, opened.topics[spec.topic][0])
        twist = getattr(msg, "twist", msg)
        moving = max(abs(twist.linear.x), abs(twist.linear.y), abs(twist.angular.z)) > spec.threshold
        rows.append((_stamp(msg, t_ns, opened.start_ns, ros), float(moving)))
    if len(rows) < 2:
        raise ValidationError(f"{source}: {spec.topic}: {len(rows)} command message(s); the window needs at least 2 "
                              "(give it with --window)")
    arr = np.array(rows)
    order = np.argsort(arr[:, 0], kind="stable")
    arr = arr[order]
    last = np.ones(arr.shape[0], dtype=bool)
    last[:-1] = np.diff(arr[:, 0]) > 0  # the latest command at a stamp holds
    if not last.all():
        notes.append(f"{spec.topic}: {int((~last).sum())} command(s) superseded at the same stamp")
    arr = arr[last]
    return MotorLog(time_s=arr[:, 0], torque_nm=None, velocity_rad_s=None, motor_names=[],
                    command=np.where(arr[:, 1] > 0, WALK, STAND), source=f"{source} {spec.topic}",
                    locate=lambda r: f"command message {r}")


def _pose_from_topic(source: str, opened: _Opened, spec: PoseSpec, ros: RosSpec, notes: list[str]) -> PoseTrack:
    conns = _check_topic(opened, source, spec.topic, POSES, "pose")
    if conns is None:
        raise _missing_topic(source, opened, spec.topic, "base pose", "set pose.topic in the log format")
    msgtype = opened.topics[spec.topic][0]
    rows = []
    for _, t_ns, raw in opened.messages(conns):
        msg = opened.deserialize(raw, msgtype)
        pose = msg.pose.pose if hasattr(msg.pose, "pose") else msg.pose
        p, q = pose.position, pose.orientation
        rows.append((_stamp(msg, t_ns, opened.start_ns, ros), p.x, p.y, q.x, q.y, q.z, q.w))
    if len(rows) < 2:
        raise ValidationError(f"{source}: {spec.topic}: {len(rows)} pose message(s); at least 2 are needed")
    arr = np.array(rows, dtype=float)
    t, v = _dedupe(source, spec.topic, arr[:, 0], arr[:, 1:], notes)
    yaw = yaw_from_quaternion(v[:, 2], v[:, 3], v[:, 4], v[:, 5])
    return PoseTrack(t, v[:, :2], yaw, f"{source} {spec.topic}", f"{spec.topic} ({msgtype.replace('/msg/', '/')})")


def _pose_from_tf(source: str, opened: _Opened, spec: PoseSpec, ros: RosSpec, notes: list[str]) -> PoseTrack:
    from .frames import FrameTree

    tree = FrameTree(source)
    found = False
    for topic in spec.tf_topics:
        conns = _check_topic(opened, source, topic, TF, "tf pose")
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
        raise _missing_topic(source, opened, spec.tf_topics[0], "tf frames", "set pose.tf_topics in the log format")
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


def read_bag(path: str | Path, fmt: LogFormat | None = None, *, need_joints: bool = True,
             joints: bool = True) -> BagLog:
    """Read the topics of ``fmt``'s topic map from a ROS 1 bag, a rosbag2 file or folder, or an MCAP file.

    ``need_joints``: a missing joint-states topic is an error (else the log has no motor
    part); ``joints=False`` does not read the joint states at all (a rotation needs none). Any problem with the file (not a bag, truncated, corrupt messages, a topic of
    the wrong type) is a :class:`ValidationError` naming the file.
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
        with _open(file) as opened:
            if ros.joint_states is not None and joints:
                out.motor_groups = _joint_groups(source, opened, ros, out.notes)
                if not out.motor_groups and need_joints:
                    raise _missing_topic(source, opened, ros.joint_states, "joint states (energy)",
                                         "set ros.joint_states in the log format")
            out.command = _command(source, opened, ros, out.notes)
            if fmt.pose is not None:
                if fmt.pose.source == "odometry":
                    out.pose = _pose_from_topic(source, opened, fmt.pose, ros, out.notes)
                elif fmt.pose.source == "tf":
                    out.pose = _pose_from_tf(source, opened, fmt.pose, ros, out.notes)
                else:
                    raise ValidationError(f"{source}: pose source 'mocap' is a CSV file, not a bag topic; "
                                          "use odometry or tf for a bag")
    except _Unreadable as exc:
        kind = {".bag": "ROS 1 bag", ".mcap": "MCAP file", ".db3": "rosbag2 sqlite3 file"}.get(
            file.suffix.lower(), "bag")
        raise ValidationError(f"{source}: not a readable {kind} (truncated or corrupt?): {exc}") from None
    for group in out.motor_groups:
        group.files = [file]
    return out
