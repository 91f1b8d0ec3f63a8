"""Framing of the impulse-applicator serial protocol, version 3 (see docs/device.md).

Every device line is ``<payload>*XXXX`` where XXXX is the CRC-16/CCITT-FALSE of the
payload in upper-case hex. A reply payload is ``<code> <REASON> [tag=N] key=value ...``;
an asynchronous event payload is ``!<NAME> key=value ...``. A host line may end in
`` #N`` (a tag, 0..65535) before its checksum; the reply to it carries ``tag=N``, so a
reply is told apart from a stale one (an earlier command's, or the answer to garbage
another program put on the line).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from sawbench.device.errors import ProtocolError

PROTOCOL_VERSION = 3
MAX_TAG = 65535
# Where a line of the device can start inside a garbled one: an event or a status code.
_LINE_START = re.compile(rb"!|[1-5]\d\d [A-Z]")


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def frame(command: str, tag: int | None = None) -> bytes:
    """Encode one host command (with ``#tag`` when given), its checksum and newline."""
    if "\n" in command or "*" in command or "#" in command:
        raise ValueError(f"invalid command text {command!r}")
    if tag is not None:
        if not 0 <= tag <= MAX_TAG:
            raise ValueError(f"tag {tag} outside 0..{MAX_TAG}")
        command = f"{command} #{tag}"
    payload = command.encode("ascii")
    return payload + b"*%04X\n" % crc16(payload)


@dataclass(frozen=True)
class Reply:
    """A reply to one command; ``tag`` is the tag of the line it answers (None: untagged)."""

    code: int
    reason: str
    fields: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.code == 200

    @property
    def tag(self) -> int | None:
        value = self.fields.get("tag")
        return int(value) if value is not None and value.isdigit() else None


@dataclass(frozen=True)
class Event:
    """An asynchronous event such as ``!FIRED`` or ``!STATE``."""

    name: str
    fields: dict[str, str] = field(default_factory=dict)


def _fields(tokens: list[str], line: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for tok in tokens:
        key, sep, value = tok.partition("=")
        if not sep or not key:
            raise ProtocolError(f"garbled line from device: {line!r}")
        out[key] = value
    return out


def parse_line(raw: bytes) -> Reply | Event:
    """Verify and parse one line (with or without its line ending)."""
    try:
        line = raw.rstrip(b"\r\n").decode("ascii")
    except UnicodeDecodeError:
        raise ProtocolError(f"garbled line from device (not ASCII): {raw!r}") from None
    payload, star, check = line.rpartition("*")
    if not star or len(check) != 4 or any(c not in "0123456789ABCDEF" for c in check):
        raise ProtocolError(f"garbled line from device (no checksum): {line!r}")
    if crc16(payload.encode("ascii")) != int(check, 16):
        raise ProtocolError(f"bad checksum in line from device: {line!r}")
    tokens = payload.split()
    if not tokens:
        raise ProtocolError(f"garbled line from device (empty): {line!r}")
    if tokens[0].startswith("!"):
        return Event(tokens[0][1:], _fields(tokens[1:], line))
    if len(tokens) < 2 or not (tokens[0].isdigit() and len(tokens[0]) == 3):
        raise ProtocolError(f"garbled line from device (no status code): {line!r}")
    return Reply(int(tokens[0]), tokens[1], _fields(tokens[2:], line))


def recover_line(raw: bytes) -> tuple[Reply | Event, int]:
    """Parse ``raw``, or the valid line its end holds after garbage: (item, bytes skipped).

    Noise on the line (a second program writing, a loose cable) can run into the start of
    a line; the checksum then fails for the whole, but the device's line is intact behind
    the noise. Raises :class:`ProtocolError` when no suffix is a valid line.
    """
    try:
        return parse_line(raw), 0
    except ProtocolError as first:
        for match in _LINE_START.finditer(raw, 1):
            try:
                return parse_line(raw[match.start():]), match.start()
            except ProtocolError:
                continue
        raise first
