"""pyserial client for the impulse applicator.

Typical use::

    with ImpulseApplicator.open("/dev/ttyACM0") as dev:
        result = dev.fire(300, arm=True)
        print(result.requested_ms, result.edge_interval_ms, result.measured_duration_ms, result.peak_force_n)

Opening the port of a stock Uno resets it (DTR auto-reset) and its bootloader ignores
input for about 1.5 s, so the handshake repeats HELLO until a deadline (5 s by default).
Keep one connection open for a whole session: every open resets the board.

Every read has a deadline, so no call can hang: a silent device raises
:class:`DeviceTimeout`, an unplugged one :class:`DeviceDisconnected`, a refused command
:class:`CommandRefused`. A corrupted line is skipped (counted in ``corrupt_lines``);
when it may have been the fire record, the record is read again with ``LAST``.
"""
from __future__ import annotations

import time
from typing import Any, Callable

from sawbench.device.errors import (
    CommandRefused,
    DeviceDisconnected,
    DeviceError,
    DeviceTimeout,
    FireAborted,
    ProtocolError,
)
from sawbench.device.protocol import PROTOCOL_VERSION, Event, Reply, frame, parse_line
from sawbench.device.results import DeviceInfo, FireResult, Status

BAUDRATE = 115200
MAX_LINE = 512
# Time the device needs around a pull: COUPLE settle before release plus the RELEASED dwell.
FIRE_OVERHEAD_S = 0.1 + 0.5
# An Uno resets when the port opens; Optiboot then ignores input for up to ~1.5 s.
HANDSHAKE_TIMEOUT_S = 5.0
HELLO_INTERVAL_S = 0.25
TARE_TIMEOUT_S = 2.0
# Commands that can be sent again when their reply was lost (they change nothing).
_READ_ONLY = ("HELLO", "STATUS", "LAST")


def _open_serial(port: str, timeout: float) -> Any:
    try:
        import serial
    except ImportError:
        from sawbench.errors import NotAvailable

        raise NotAvailable("talking to the impulse applicator", "device") from None
    try:
        return serial.Serial(port, BAUDRATE, timeout=timeout, write_timeout=timeout)
    except (serial.SerialException, OSError) as exc:
        raise DeviceDisconnected(f"cannot open serial port {port!r}: {exc}") from None


class ImpulseApplicator:
    """Connection to one impulse applicator; see the module docstring."""

    def __init__(self, ser: Any, *, port: str = "?", timeout: float = 1.0):
        self._ser = ser
        self.port = port
        self.timeout = timeout
        self._buf = bytearray()
        self.events: list[Event] = []
        self.info: DeviceInfo | None = None
        self.boot = ""           # the device's per-boot nonce (HELLO / !BOOT)
        self.resets_seen = 0     # !BOOT events with a new nonce since the handshake
        self.corrupt_lines = 0   # lines skipped for a bad checksum or garbling

    # ---- lifetime ----
    @classmethod
    def open(cls, port: str, *, timeout: float = 1.0, handshake_timeout: float = HANDSHAKE_TIMEOUT_S,
             serial_factory: Callable[[str, float], Any] | None = None) -> "ImpulseApplicator":
        """Open ``port`` and shake hands (HELLO, repeated through the board's reset); raises DeviceError on failure."""
        ser = (serial_factory or _open_serial)(port, timeout)
        dev = cls(ser, port=port, timeout=timeout)
        try:
            dev._handshake(handshake_timeout)
        except BaseException:
            dev.close()
            raise
        return dev

    def close(self) -> None:
        try:
            self._ser.close()
        except Exception:  # closing a vanished port may fail; nothing left to do
            pass

    def __enter__(self) -> "ImpulseApplicator":
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self.disarm()  # leave the rig safe, whatever happened (ESTOP/FAULT stay: key OFF -> ON)
        except DeviceError:
            pass
        self.close()

    # ---- commands ----
    def hello(self) -> DeviceInfo:
        """HELLO: protocol and firmware versions, duration limits, reset cause, calibration."""
        info = DeviceInfo.from_fields(self.command("HELLO").fields)
        if info.protocol != PROTOCOL_VERSION:
            raise ProtocolError(f"device speaks protocol {info.protocol}, this client speaks {PROTOCOL_VERSION}")
        self.info = info
        return info

    def status(self) -> Status:
        """STATUS: state, inputs, outputs and their read-back, duration, fault, load cell."""
        return Status.from_fields(self.command("STATUS").fields)

    def arm(self) -> None:
        """ARM (needs the key switch ON, no e-stop, the coil supply read back; times out after 15 s)."""
        self.command("ARM")

    def disarm(self) -> None:
        """DISARM: back to SAFE from ARMED/FIRING/RELEASED (aborts a fire). ESTOP and FAULT
        are left only by turning the key OFF and ON (the device refuses DISARM there)."""
        self.command("DISARM")

    def set_duration(self, duration_ms: int) -> None:
        """SET DURATION_MS; the device refuses values outside its limits (CommandRefused 422)."""
        self.command(f"SET DURATION_MS {int(duration_ms)}")

    def tare(self, wait: bool = True) -> None:
        """TARE the load cell (the next 8 samples become zero); ``wait`` until it is done."""
        self.command("TARE")
        if not wait:
            return
        deadline = time.monotonic() + TARE_TIMEOUT_S
        while time.monotonic() < deadline:
            st = self.status()
            if st.tared and not st.taring:
                return
            if not st.load_cell:
                break
            time.sleep(0.05)
        raise DeviceError("TARE did not complete: the load cell stopped answering")

    def set_load_cell_calibration(self, counts_per_newton: int) -> None:
        """SET LC_CAL: stored in the device's EEPROM with a CRC, restored at every boot."""
        self.command(f"SET LC_CAL {int(counts_per_newton)}")

    def last(self) -> FireResult | None:
        """LAST: the most recent fire record of this boot (None if there was none)."""
        reply = self.command("LAST")
        if reply.fields.get("seq", "0") == "0":
            return None
        return FireResult.from_fields(reply.fields)

    def fire(self, duration_ms: int | None = None, *, arm: bool = False, tare: bool | None = None,
             timeout: float | None = None) -> FireResult:
        """Fire once and wait for the device's record.

        ``duration_ms`` (if given) is set first; ``tare`` (default: when a live load cell
        is reported) tares right before; ``arm=True`` arms last, so COUPLE is energised
        only for the fire. Raises :class:`FireAborted` (with ``.result``) if the pull was
        cut short, :class:`DeviceError` if the board reset meanwhile (record lost).
        """
        if duration_ms is not None:
            self.set_duration(duration_ms)
        st = self.status()
        if tare is None:
            tare = st.load_cell
        if tare:
            self.tare()
        if arm:
            self.arm()
        self.events = [e for e in self.events if e.name != "FIRED"]
        boot, resets, corrupt = self.boot, self.resets_seen, self.corrupt_lines
        try:
            reply = self.command("FIRE")
            seq = int(reply.fields.get("seq", "0"))
            pull_s = int(reply.fields.get("dur_ms", "1000")) / 1000.0
        except DeviceTimeout:
            if self.corrupt_lines == corrupt:
                raise
            # the reply was garbled: did the device fire?
            now = self.status()
            if now.fires != st.fires + 1 or now.boot != boot:
                raise
            seq, pull_s = now.fires, now.duration_ms / 1000.0
        wait = timeout if timeout is not None else pull_s + FIRE_OVERHEAD_S + 3.0
        fields = self._wait_fire_record(seq, boot, wait, resets)
        result = FireResult.from_fields(fields)
        if result.aborted:
            raise FireAborted(result)
        return result

    def _wait_fire_record(self, seq: int, boot: str, timeout: float, resets: int) -> dict[str, str]:
        """The ``!FIRED`` fields of fire ``seq`` of boot ``boot``; re-read with LAST after a corrupt line."""
        deadline = time.monotonic() + timeout
        corrupt = self.corrupt_lines

        def mine(fields: dict[str, str]) -> bool:
            return fields.get("seq") == str(seq) and (not boot or fields.get("boot") == boot)

        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise DeviceTimeout(f"no record of fire #{seq} from {self.port!r}")
            try:
                return self.wait_event("FIRED", min(remaining, 0.3), lambda e: mine(e.fields)).fields
            except DeviceTimeout:
                pass
            if self.resets_seen != resets:
                raise DeviceError(f"the device reset during fire #{seq}; its record is lost (check the rig "
                                  "before firing again)")
            if self.corrupt_lines != corrupt:  # the record may have been the garbled line
                reply = self.command("LAST")
                if mine(reply.fields):
                    return reply.fields

    # ---- plumbing ----
    def command(self, text: str, timeout: float | None = None) -> Reply:
        """Send one command and return its 200 reply; other codes raise CommandRefused.

        Corrupt lines are skipped; a read-only command (HELLO, STATUS, LAST) whose reply
        was lost is sent once more.
        """
        retries = 1 if text.split()[0].upper() in _READ_ONLY else 0
        self._write(frame(text))
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        corrupt = self.corrupt_lines
        while True:
            try:
                item = self._next_item(deadline, text)
            except DeviceTimeout:
                if retries and self.corrupt_lines != corrupt:
                    retries -= 1
                    self._write(frame(text))
                    deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
                    continue
                raise
            if item is None:
                continue
            if isinstance(item, Event):
                self._note_event(item)
                continue
            if "echo" in item.fields and not text.upper().startswith("HELLO"):
                continue  # a late answer to an earlier HELLO of the handshake
            if not item.ok:
                raise CommandRefused(text, item.code, item.reason, item.fields)
            return item

    def wait_event(self, name: str, timeout: float, match: Callable[[Event], bool] | None = None) -> Event:
        """Return (and remove) the first event ``name`` matching ``match``, reading until ``timeout``."""
        deadline = time.monotonic() + timeout
        while True:
            for i, ev in enumerate(self.events):
                if ev.name == name and (match is None or match(ev)):
                    return self.events.pop(i)
            item = self._next_item(deadline, f"event {name}")
            if item is None:
                continue
            if isinstance(item, Event):
                self._note_event(item)
            elif "echo" not in item.fields:
                raise ProtocolError(f"unexpected reply while waiting for {name}: {item}")

    def _next_item(self, deadline: float, what: str) -> Reply | Event | None:
        """The next parsed line, or None for a corrupt one (counted, skipped)."""
        raw = self._readline(deadline, what)
        try:
            return parse_line(raw)
        except ProtocolError:
            self.corrupt_lines += 1
            return None

    def _note_event(self, ev: Event) -> None:
        if ev.name == "BOOT" and ev.fields.get("boot", "") != self.boot:
            self.resets_seen += 1
            self.boot = ev.fields.get("boot", "")
        self.events.append(ev)

    def _handshake(self, timeout: float) -> None:
        """Drop start-up noise, then HELLO every 0.25 s until it is answered or ``timeout`` passes.

        An Uno resets when its port is opened, and its bootloader swallows what arrives in the
        first ~1.5 s: a single HELLO would be lost. Each HELLO carries a token the device
        echoes, so late answers to earlier ones are recognised and ignored later.
        """
        deadline = time.monotonic() + timeout
        try:
            self._ser.reset_input_buffer()
        except Exception as exc:
            raise DeviceDisconnected(f"serial port {self.port!r} failed: {exc}") from None
        tokens: set[str] = set()
        next_send = 0.0
        while True:
            now = time.monotonic()
            if now >= deadline:
                raise DeviceTimeout(f"no answer to HELLO from {self.port!r} within {timeout:g} s "
                                    "(is it the impulse applicator, at 115200 baud?)")
            if now >= next_send:
                token = str(len(tokens) + 1)
                tokens.add(token)
                self._write(frame(f"HELLO {token}"))
                next_send = now + HELLO_INTERVAL_S
            try:
                item = self._next_item(min(deadline, next_send), "HELLO")
            except DeviceTimeout:
                continue
            if item is None or isinstance(item, Event):
                continue  # boot banner, partial line from before the reset
            if item.fields.get("echo") not in tokens:
                continue
            if not item.ok:
                raise CommandRefused("HELLO", item.code, item.reason, item.fields)
            info = DeviceInfo.from_fields(item.fields)
            if info.protocol != PROTOCOL_VERSION:
                raise ProtocolError(
                    f"device speaks protocol {info.protocol}, this client speaks {PROTOCOL_VERSION}")
            self.info = info
            self.boot = info.boot
            self.events.clear()
            return

    def _write(self, data: bytes) -> None:
        try:
            self._ser.write(data)
            self._ser.flush()
        except Exception as exc:  # serial.SerialException, SerialTimeoutException, OSError
            raise DeviceDisconnected(f"serial port {self.port!r} failed while writing: {exc}") from None

    def _readline(self, deadline: float, what: str) -> bytes:
        while True:
            nl = self._buf.find(b"\n")
            if nl >= 0:
                line = bytes(self._buf[: nl + 1])
                del self._buf[: nl + 1]
                return line
            if len(self._buf) > MAX_LINE:
                self._buf.clear()
                self.corrupt_lines += 1
                raise ProtocolError(f"garbled data from device: no line end in {MAX_LINE} bytes")
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise DeviceTimeout(f"device on {self.port!r} did not answer {what!r} in time")
            try:
                self._ser.timeout = min(remaining, 0.1)
                chunk = self._ser.read(max(1, min(self._ser.in_waiting, 256)))
            except Exception as exc:  # SerialException on unplug, OSError, TypeError on closed fd
                raise DeviceDisconnected(f"serial port {self.port!r} failed (unplugged?): {exc}") from None
            self._buf += chunk
