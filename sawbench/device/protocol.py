"""Framing of the impulse-applicator serial protocol, version 2 (see docs/device.md).

Every device line is ``<payload>*XXXX`` where XXXX is the CRC-16/CCITT-FALSE of the
payload in upper-case hex. A reply payload is ``<code> <REASON> key=value ...``; an
asynchronous event payload is ``!<NAME> key=value ...``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from sawbench.device.errors import ProtocolError

PROTOCOL_VERSION = 2


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def frame(command: str) -> bytes:
    """Encode one host command with its checksum and newline."""
    if "\n" in command or "*" in command:
        raise ValueError(f"invalid command text {command!r}")
    payload = command.encode("ascii")
    return payload + b"*%04X\n" % crc16(payload)


@dataclass(frozen=True)
class Reply:
    """A reply to one command."""

    code: int
    reason: str
    fields: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.code == 200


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
