"""ROS 1 bags (format 2.0) read chunk by chunk, without an index of every message in memory.

A ROS 1 bag is a sequence of records: the bag header (where the index section starts),
*chunks* (compressed blocks of connection and message-data records, in recording order),
and at the end the index section: one connection record per topic and publisher, and one
chunk-info record per chunk (its position, time span and message count per connection).
The ``rosbags`` reader loads an index entry for every message when it opens a bag, about
175 bytes each: 200 MB for a million messages before one is read. Here the index section
gives the connections and the counts, and the chunks are then read one at a time in file
order, so memory holds one chunk; the messages of a chunk are handed on in time order.
The message types come from the bag's own definitions (``rosbags.typesys``).
"""
from __future__ import annotations

import bz2
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Iterator

MAGIC = b"#ROSBAG V2.0\n"
OP_MESSAGE, OP_BAG_HEADER, OP_CHUNK, OP_CHUNK_INFO, OP_CONNECTION = 2, 3, 5, 6, 7


class Ros1Error(Exception):
    """The file is not a readable ROS 1 bag (with what is wrong)."""


@dataclass(frozen=True)
class Ros1Ext:
    callerid: str | None
    latching: int | None


@dataclass(frozen=True)
class Ros1Connection:
    """One topic and publisher of the bag (what :mod:`sawbench.logs.bagfile` needs of a connection)."""

    id: int
    topic: str
    msgtype: str        # pkg/msg/Name
    msgdef: str
    msgcount: int
    ext: Ros1Ext


def _fields(header: bytes) -> dict[str, bytes]:
    out, i = {}, 0
    while i < len(header):
        (n,) = struct.unpack_from("<I", header, i)
        name, sep, value = header[i + 4:i + 4 + n].partition(b"=")
        if not sep or i + 4 + n > len(header):
            raise Ros1Error("a record header is damaged")
        out[name.decode()] = value
        i += 4 + n
    return out


def _record(f: BinaryIO) -> tuple[dict[str, bytes], bytes] | None:
    """The next record at the file position, or None at the end of the file."""
    head = f.read(4)
    if not head:
        return None
    if len(head) < 4:
        raise Ros1Error("the file ends inside a record")
    (n,) = struct.unpack("<I", head)
    header = f.read(n)
    size = f.read(4)
    if len(header) < n or len(size) < 4:
        raise Ros1Error("the file ends inside a record")
    (length,) = struct.unpack("<I", size)
    data = f.read(length)
    if len(data) < length:
        raise Ros1Error("the file ends inside a record")
    return _fields(header), data


def _records_in(block: bytes) -> Iterator[tuple[dict[str, bytes], memoryview]]:
    view, i = memoryview(block), 0
    while i < len(block):
        (n,) = struct.unpack_from("<I", block, i)
        header = _fields(block[i + 4:i + 4 + n])
        (size,) = struct.unpack_from("<I", block, i + 4 + n)
        start = i + 8 + n
        if start + size > len(block):
            raise Ros1Error("a chunk is damaged")
        yield header, view[start:start + size]
        i = start + size


def _op(fields: dict[str, bytes]) -> int:
    return fields["op"][0] if "op" in fields and fields["op"] else -1


def _time_ns(raw: bytes) -> int:
    sec, nsec = struct.unpack("<II", raw)
    return sec * 1_000_000_000 + nsec


def _msgtype(name: str) -> str:
    pkg, _, msg = name.partition("/")
    return f"{pkg}/msg/{msg}" if msg and "/msg/" not in name else name


def _decompress(compression: bytes, data: bytes) -> bytes:
    if compression == b"none":
        return data
    if compression == b"bz2":
        return bz2.decompress(data)
    if compression == b"lz4":
        from lz4.frame import decompress  # a dependency of rosbags
        return decompress(data)
    raise Ros1Error(f"unknown chunk compression {compression.decode(errors='replace')!r}")


class Ros1Bag:
    """An open ROS 1 bag: ``connections``, ``start_ns``/``end_ns``, :meth:`messages` and :meth:`deserialize`."""

    def __init__(self, path: Path):
        self._f = open(path, "rb")
        try:
            self._open()
        except BaseException:
            self._f.close()
            raise

    def _open(self) -> None:
        f = self._f
        if f.read(len(MAGIC)) != MAGIC:
            raise Ros1Error("no ROS 1 bag header (#ROSBAG V2.0)")
        rec = _record(f)
        if rec is None or _op(rec[0]) != OP_BAG_HEADER:
            raise Ros1Error("no bag header record")
        index_pos = struct.unpack("<Q", rec[0]["index_pos"])[0]
        conn_count = struct.unpack("<I", rec[0]["conn_count"])[0]
        chunk_count = struct.unpack("<I", rec[0]["chunk_count"])[0]
        if index_pos == 0:
            raise Ros1Error("the bag has no index (its recording did not end)")
        f.seek(index_pos)
        conns: dict[int, tuple[str, dict[str, bytes]]] = {}
        counts: dict[int, int] = {}
        self._chunks: list[int] = []
        times: list[int] = []
        for _ in range(conn_count + chunk_count):
            rec = _record(f)
            if rec is None:
                raise Ros1Error("the index section ends early")
            fields, data = rec
            if _op(fields) == OP_CONNECTION:
                conns[struct.unpack("<I", fields["conn"])[0]] = (fields["topic"].decode(), _fields(data))
            elif _op(fields) == OP_CHUNK_INFO:
                self._chunks.append(struct.unpack("<Q", fields["chunk_pos"])[0])
                times += [_time_ns(fields["start_time"]), _time_ns(fields["end_time"])]
                for k in range(0, len(data), 8):
                    cid, n = struct.unpack_from("<II", data, k)
                    counts[cid] = counts.get(cid, 0) + n
        self.connections = [
            Ros1Connection(cid, topic, _msgtype(h["type"].decode()), h.get("message_definition", b"").decode(),
                           counts.get(cid, 0),
                           Ros1Ext(h["callerid"].decode() if "callerid" in h else None,
                                   int(h["latching"].decode() or 0) if "latching" in h else None))
            for cid, (topic, h) in sorted(conns.items())]
        self.start_ns = min(times) if times else 0
        self.end_ns = max(times) if times else 0
        self._chunks.sort()
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self._store = get_typestore(Stores.EMPTY)
        types: dict = {}
        for c in self.connections:
            types.update(get_types_from_msg(c.msgdef, c.msgtype))
        self._store.register(types)

    def messages(self, connections) -> Iterator[tuple[Ros1Connection, int, bytes]]:
        """(connection, log time in ns, raw message) of ``connections``, chunk by chunk, in time order."""
        by_id = {c.id: c for c in connections}
        for pos in self._chunks:
            self._f.seek(pos)
            rec = _record(self._f)
            if rec is None or _op(rec[0]) != OP_CHUNK:
                raise Ros1Error(f"no chunk at byte {pos}")
            fields, data = rec
            block = _decompress(fields.get("compression", b"none"), data)
            found = []
            for header, payload in _records_in(block):
                if _op(header) == OP_MESSAGE:
                    cid = struct.unpack("<I", header["conn"])[0]
                    if cid in by_id:
                        found.append((_time_ns(header["time"]), len(found), cid, bytes(payload)))
            found.sort()
            for t, _, cid, raw in found:
                yield by_id[cid], t, raw

    def deserialize(self, raw: bytes, msgtype: str):
        return self._store.deserialize_ros1(raw, msgtype)

    def close(self) -> None:
        self._f.close()
