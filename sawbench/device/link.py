"""The serial line to the impulse applicator: tagged commands, their replies, events, noise.

Other programs write to serial ports too (ModemManager probes every new port with AT
commands, a second terminal, a loose cable), and the device answers what they send.
So each command goes out as ``\\n`` (ending whatever partial line is in the device's
buffer) + ``COMMAND #TAG*CRC``; what already arrived is read first (events kept, stale
replies and garbage counted); and the reply is the one that carries the command's tag.
Every other reply is stale and skipped: a late answer to one of this connection's own
lines (a reply that was given up on, a handshake HELLO answered twice) silently, any other
one counted as noise. Garbage in front of a line is cut off, and a line that cannot be
read at all is skipped and counted. :meth:`Link.noise` says how
much was skipped, and ``on_noise`` is told after each command that met some.
"""
from __future__ import annotations

import random
import time
from typing import Any, Callable

from sawbench.device.errors import DeviceDisconnected, DeviceTimeout, ProtocolError
from sawbench.device.protocol import MAX_TAG, Event, Reply, frame, recover_line

# The longest device line is 283 bytes (the firmware's LineWriter::kMax); a run without a line
# end longer than this is noise.
MAX_LINE = 512


class Link:
    """One open serial port; see the module docstring."""

    def __init__(self, ser: Any, port: str, on_event: Callable[[Event], None]):
        self._ser = ser
        self.port = port
        self._buf = bytearray()
        self._tag = random.randrange(1, MAX_TAG)  # unlike the tags of an earlier connection
        self._on_event = on_event
        self.on_noise: Callable[[str], None] | None = None
        self.corrupt_lines = 0    # lines skipped: bad checksum, garbled
        self.garbage_bytes = 0    # bytes skipped that were no line of the device
        self.stale_replies = 0    # replies to other lines than the command waited for
        self._unanswered: set[int] = set()  # tags sent whose reply has not been taken: a late one is ours

    # ---- writing ----
    def next_tag(self) -> int:
        self._tag = self._tag % MAX_TAG + 1
        return self._tag

    def write(self, data: bytes) -> None:
        try:
            self._ser.write(data)
            self._ser.flush()
        except Exception as exc:  # serial.SerialException, SerialTimeoutException, OSError
            raise DeviceDisconnected(f"serial port {self.port!r} failed while writing: {exc}") from None

    def send(self, text: str, tag: int) -> None:
        """A newline (ends any partial line in the device), then the tagged command."""
        self.write(b"\n" + frame(text, tag))
        self._unanswered.add(tag)

    def answered(self, tag: int) -> None:
        """The reply to ``tag`` was taken (by a caller reading items itself, as the handshake does)."""
        self._unanswered.discard(tag)

    def reset_input(self) -> None:
        """Forget everything received so far (start-up noise before the handshake)."""
        try:
            self._ser.reset_input_buffer()
        except Exception as exc:
            raise DeviceDisconnected(f"serial port {self.port!r} failed: {exc}") from None
        self._buf.clear()

    # ---- reading ----
    def drain(self) -> None:
        """Read what has arrived already, without waiting: events are kept, the rest counted."""
        while True:
            try:
                waiting = self._ser.in_waiting
                if waiting:
                    self._buf += self._ser.read(waiting)
            except Exception as exc:
                raise DeviceDisconnected(f"serial port {self.port!r} failed (unplugged?): {exc}") from None
            while b"\n" in self._buf:
                item = self._parse(self._take_line())
                if isinstance(item, Event):
                    self._on_event(item)
                elif item is not None:
                    self.skip_reply(item)
            self._trim()
            if not waiting:
                return

    def read_item(self, deadline: float, what: str) -> Reply | Event | None:
        """The next line, parsed; None for one that cannot be read (counted, skipped)."""
        return self._parse(self._readline(deadline, what))

    def reply(self, tag: int, deadline: float, what: str) -> Reply:
        """The reply carrying ``tag``; events on the way are handed on, other replies skipped."""
        while True:
            item = self.read_item(deadline, what)
            if item is None:
                continue
            if isinstance(item, Event):
                self._on_event(item)
            elif item.tag == tag:
                self.answered(tag)
                return item
            else:
                self.skip_reply(item)

    def skip_reply(self, item: Reply) -> None:
        """A reply nobody waits for: a late answer to one of our own lines (dropped), or noise (counted)."""
        if item.tag in self._unanswered:
            self._unanswered.discard(item.tag)
        else:
            self.stale_replies += 1

    def noise(self) -> dict[str, int]:
        """How much was skipped so far."""
        return {"corrupt_lines": self.corrupt_lines, "garbage_bytes": self.garbage_bytes,
                "stale_replies": self.stale_replies}

    def report_noise(self, before: dict[str, int]) -> None:
        """Tell ``on_noise`` what was skipped since ``before`` (a :meth:`noise` snapshot)."""
        now = self.noise()
        diff = {k: now[k] - before[k] for k in now if now[k] != before[k]}
        if not diff or self.on_noise is None:
            return
        parts = [f"{n} {label}" for key, label in (("stale_replies", "stale replies"),
                                                    ("garbage_bytes", "bytes of garbage"),
                                                    ("corrupt_lines", "unreadable lines"))
                 if (n := diff.get(key))]
        self.on_noise(f"skipped {', '.join(parts)} on {self.port} (another program writing to the port? "
                      "see docs/device.md, 'Noise on the line')")

    def _parse(self, raw: bytes) -> Reply | Event | None:
        try:
            item, skipped = recover_line(raw)
        except ProtocolError:
            self.corrupt_lines += 1
            self.garbage_bytes += len(raw)
            return None
        self.garbage_bytes += skipped
        return item

    def _take_line(self) -> bytes:
        nl = self._buf.index(b"\n")
        line = bytes(self._buf[: nl + 1])
        del self._buf[: nl + 1]
        return line

    def _trim(self) -> None:
        """A run without a line end: keep only its tail, where a line may be starting."""
        if len(self._buf) > MAX_LINE:
            cut = len(self._buf) - MAX_LINE // 2
            self.garbage_bytes += cut
            del self._buf[:cut]

    def _readline(self, deadline: float, what: str) -> bytes:
        while True:
            if b"\n" in self._buf:
                return self._take_line()
            self._trim()
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise DeviceTimeout(f"device on {self.port!r} did not answer {what!r} in time")
            try:
                self._ser.timeout = min(remaining, 0.1)
                chunk = self._ser.read(max(1, min(self._ser.in_waiting, 4096)))
            except Exception as exc:  # SerialException on unplug, OSError, TypeError on closed fd
                raise DeviceDisconnected(f"serial port {self.port!r} failed (unplugged?): {exc}") from None
            self._buf += chunk

    def close(self) -> None:
        try:
            self._ser.close()
        except Exception:  # closing a vanished port may fail; nothing left to do
            pass
