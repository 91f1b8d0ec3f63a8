"""Opening a bag (ROS 1, rosbag2 sqlite3 or MCAP, an MCAP file) with the ``rosbags`` library, and
what every topic reader shares: the topic check, a message's time, publisher names, and the
errors that say how to repair a truncated file or order stamps that go backwards.

``rosbags`` is a maintained, pure-Python reader and writer of all three formats that needs
no ROS installation; the message definitions come from the file itself (MCAP, recent
sqlite3 bags and ROS 1 bags embed them; older sqlite3 bags fall back to the standard ROS 2
types). ROS 1 bags are read chunk by chunk (:mod:`sawbench.logs.bagros1`), with rosbags'
message types and deserialiser.
"""
from __future__ import annotations

import struct
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from ..errors import ValidationError
from .formats import RosSpec
from .motorlog import close_matches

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

    from .bagros1 import Ros1Error

    return (AnyReaderError, Reader1Error, Reader2Error, SerdeError, TypesysError, apsw.Error, OSError, Ros1Error,
            struct.error, ValueError, IndexError, KeyError, UnicodeDecodeError, AssertionError, EOFError)


@dataclass
class Opened:
    """An open bag: its topics (name -> (message type, connections)), its start, and readers."""

    topics: dict[str, tuple[str, list]]
    start_ns: int
    messages: object     # callable(connections) -> iterator of (connection, time_ns, raw)
    deserialize: object  # callable(raw, msgtype) -> message
    end_ns: int = 0      # the last message's log time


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


class Unreadable(Exception):
    """The bag library could not read the file (wraps its error, whatever its type)."""


def _guarded(fn):
    """``fn`` with the bag library's errors turned into :class:`Unreadable`."""
    errors = _reader_errors()

    def call(*args):
        try:
            return fn(*args)
        except errors as exc:
            raise Unreadable(" ".join(str(a) for a in exc.args) or type(exc).__name__) from None
    return call


def _guarded_messages(messages):
    errors = _reader_errors()

    def iterate(conns):
        try:
            yield from messages(conns)
        except errors as exc:
            raise Unreadable(" ".join(str(a) for a in exc.args) or type(exc).__name__) from None
    return iterate


def _index(connections) -> dict[str, tuple[str, list]]:
    topics: dict[str, tuple[str, list]] = {}
    for c in connections:
        topics.setdefault(c.topic, (c.msgtype, []))[1].append(c)
    return topics


@contextmanager
def open_bag(path: Path) -> Iterator[Opened]:
    """Open a ``.bag``, ``.mcap`` or ``.db3`` file; every library error becomes :class:`Unreadable`."""
    name = path.name.lower()
    if name.endswith(".bag"):
        from .bagros1 import Ros1Bag

        reader = _guarded(Ros1Bag)(path)
        try:
            yield Opened(_index(reader.connections), reader.start_ns, _guarded_messages(reader.messages),
                         _guarded(reader.deserialize), reader.end_ns)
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
        yield Opened(_index(storage.connections), int(storage.metadata.start_time),
                     _guarded_messages(storage.messages), _guarded(store.deserialize_cdr),
                     int(storage.metadata.end_time))
    finally:
        storage.close()


def stamp_of(msg, t_ns: int, start_ns: int, ros: RosSpec) -> float:
    header = getattr(msg, "header", None)
    if ros.stamp == "header" and header is not None:
        st = header.stamp
        return ((int(st.sec) * 1_000_000_000 + int(st.nanosec)) - start_ns) * 1e-9
    return (t_ns - start_ns) * 1e-9


def check_topic(opened: Opened, source: str, topic: str, types: tuple[str, ...], what: str) -> list | None:
    if topic not in opened.topics:
        return None
    msgtype, conns = opened.topics[topic]
    if msgtype not in types:
        raise ValidationError(f"{source}: topic {topic} has type {msgtype}; the {what} needs "
                              f"{' or '.join(sorted({t.replace('/msg/', '/') for t in types}))}")
    return conns


def missing_topic(source: str, opened: Opened, topic: str, what: str, hint: str) -> ValidationError:
    have = sorted(opened.topics)
    return ValidationError(f"{source}: no topic {topic} for the {what}{close_matches(topic, have)}; the bag has: "
                           + (", ".join(f"{t} ({opened.topics[t][0]})" for t in have[:12]) or "no topics")
                           + f"; {hint}")

def publisher_name(conn) -> str:
    """How a connection is named to people: the ROS 1 caller id, else ``connection N``."""
    caller = getattr(getattr(conn, "ext", None), "callerid", None)
    return str(caller) if caller else f"connection {conn.id}"


def backward_error(source: str, what: str, count: int, examples: list[str]) -> ValidationError:
    """Stamps that go backwards in the order the messages were recorded: an error, not a silent re-sort."""
    return ValidationError(
        f"{source}: {what}: header stamps go backwards {count} time(s) in the order the messages were recorded "
        "(two publishers with their own clocks, or a clock that jumped?); sawbench does not re-sort them. "
        "If the arrival order is right, set `stamp: receive` in the ros: section of the log format to use it",
        examples)


REPAIR_HINTS = {
    ".mcap": "an MCAP file whose recording did not end cleanly can be recovered with the mcap CLI: "
             "`mcap recover FILE -o FIXED.mcap`, then give FIXED.mcap",
    ".db3": "a rosbag2 folder whose metadata or index is missing or stale is rebuilt by `ros2 bag reindex FOLDER`",
    ".bag": "a ROS 1 bag whose recording stopped without closing it is reindexed by `rosbag reindex FILE.bag` "
            "(keeps a .orig.bag copy)",
}


def unreadable(source: str, file: Path, why: str) -> ValidationError:
    """The error for a file the library cannot read, with how to repair a truncated one."""
    suffix = file.suffix.lower()
    kind = {".bag": "ROS 1 bag", ".mcap": "MCAP file", ".db3": "rosbag2 sqlite3 file"}.get(suffix, "bag")
    hint = REPAIR_HINTS.get(suffix, "")
    if suffix == ".mcap" and file.parent.joinpath("metadata.yaml").is_file():
        hint += "; or `ros2 bag reindex FOLDER` for the rosbag2 folder"
    return ValidationError(f"{source}: not a readable {kind} (truncated or corrupt?): {why}"
                           + (f". If it is truncated: {hint}" if hint else ""))
