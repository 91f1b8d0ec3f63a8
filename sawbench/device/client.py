"""pyserial client for the impulse applicator (protocol 3).

Typical use::

    with ImpulseApplicator.open("/dev/ttyACM0") as dev:
        result = dev.fire(300, arm=True)
        print(result.requested_ms, result.edge_interval_ms, result.measured_duration_ms, result.peak_force_n)

Opening the port of a stock Uno resets it (DTR auto-reset) and its bootloader ignores
input for up to a few seconds, so the handshake repeats HELLO until a deadline (5 s by
default). Keep one connection open for a whole session: every open resets the board.

Every read has a deadline, so no call can hang: a silent device raises
:class:`DeviceTimeout`, an unplugged one :class:`DeviceDisconnected`, a refused command
:class:`CommandRefused`. Each command is tagged and only its own reply is taken
(:mod:`sawbench.device.link`): stale replies and garbage are skipped and counted. A
command refused as damaged (402 with its tag) did not run and is sent again; so is a
command that changes nothing when repeated and whose reply was lost. FIRE is never
repeated blindly: STATUS says whether it ran. Once the device has fired, every failure
to read its record raises :class:`PullNotRecorded` with what is known of the pull.
"""
from __future__ import annotations

import time
from datetime import datetime, timezone
from typing import Any, Callable

from sawbench.device.errors import (
    CommandRefused,
    DeviceDisconnected,
    DeviceError,
    DeviceTimeout,
    FireAborted,
    ProtocolError,
    PullNotRecorded,
)
from sawbench.device.link import Link
from sawbench.device.protocol import PROTOCOL_VERSION, Event, Reply
from sawbench.device.results import DeviceInfo, FireResult, Status

BAUDRATE = 115200
# Time the device needs around a pull: COUPLE settle before release plus the RELEASED dwell.
FIRE_OVERHEAD_S = 0.1 + 0.5
# An Uno resets when the port opens; its bootloader then ignores input for up to ~4.5 s.
HANDSHAKE_TIMEOUT_S = 5.0
HELLO_INTERVAL_S = 0.25
TARE_TIMEOUT_S = 2.0
# Commands that may be sent again when their reply was lost: repeating them changes nothing.
_REPEATABLE = ("HELLO", "STATUS", "LAST", "ARM", "DISARM", "SET", "TARE")
FIRMWARE_HINT = ("flash the firmware of this sawbench version: `make -C firmware/impulse_applicator`, then "
                 "avrdude as its README says")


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


def _now_utc() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class ImpulseApplicator:
    """Connection to one impulse applicator; see the module docstring."""

    def __init__(self, ser: Any, *, port: str = "?", timeout: float = 1.0):
        self.port = port
        self.timeout = timeout
        self.link = Link(ser, port, self._note_event)
        self.events: list[Event] = []
        self.info: DeviceInfo | None = None
        self.boot = ""           # the device's per-boot nonce (HELLO / !BOOT)
        self.resets_seen = 0     # !BOOT events with a new nonce since the handshake
        self.last_fired_at = ""  # UTC time the last FIRE was accepted

    @property
    def corrupt_lines(self) -> int:
        """Lines skipped for a bad checksum or garbling."""
        return self.link.corrupt_lines

    # ---- lifetime ----
    @classmethod
    def open(cls, port: str, *, timeout: float = 1.0, handshake_timeout: float = HANDSHAKE_TIMEOUT_S,
             serial_factory: Callable[[str, float], Any] | None = None,
             on_noise: Callable[[str], None] | None = None) -> "ImpulseApplicator":
        """Open ``port`` and shake hands (HELLO, repeated through the board's reset for up to
        ``handshake_timeout`` s); ``timeout``: for each reply. Raises DeviceError on failure."""
        ser = (serial_factory or _open_serial)(port, timeout)
        dev = cls(ser, port=port, timeout=timeout)
        dev.link.on_noise = on_noise
        try:
            dev._handshake(handshake_timeout)
        except BaseException:
            dev.close()
            raise
        return dev

    def close(self) -> None:
        self.link.close()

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
        self._check_version(info)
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
        cut short, :class:`PullNotRecorded` (with ``.pull``) if the device fired but its
        record could not be read (a reset, a record that does not check out).
        """
        if duration_ms is not None:
            self.set_duration(duration_ms)
        before = self.status()
        if tare is None:
            tare = before.load_cell
        if tare:
            self.tare()
        if arm:
            self.arm()
        self.events = [e for e in self.events if e.name != "FIRED"]
        boot, resets = self.boot, self.resets_seen
        seq, requested_ms = self._start_fire(before)
        pull = {"seq": seq, "boot": boot, "requested_ms": requested_ms, "fired_at": _now_utc(), "fields": None}
        wait = timeout if timeout is not None else requested_ms / 1000.0 + FIRE_OVERHEAD_S + max(3.0, self.timeout)
        self.last_fired_at = pull["fired_at"]
        try:
            fields = self._wait_fire_record(seq, boot, wait, resets)
        except DeviceError as exc:
            raise PullNotRecorded(f"fire #{seq} went out but its record was not read: {exc}", pull) from None
        try:
            result = FireResult.from_fields(fields)
        except ProtocolError as exc:
            raise PullNotRecorded(f"fire #{seq}: {exc}", {**pull, "fields": dict(fields)}) from None
        if result.aborted:
            raise FireAborted(result)
        return result

    def _start_fire(self, before: Status) -> tuple[int, int]:
        """FIRE; (seq, requested ms). Lines are handled in order, so when FIRE's reply is lost a
        STATUS sent after it tells whether it ran; only a FIRE that provably did not is sent again."""
        for attempt in (1, 2):
            unknown = {"seq": None, "boot": self.boot, "requested_ms": before.duration_ms,
                       "fired_at": _now_utc(), "fields": None}
            try:
                reply = self.command("FIRE")
                return int(reply.fields.get("seq", "0")), int(reply.fields.get("dur_ms", before.duration_ms))
            except DeviceDisconnected as exc:
                raise PullNotRecorded(f"the port failed while FIRE was on its way; it may have fired ({exc})",
                                      unknown) from None
            except DeviceTimeout as lost:
                try:
                    now = self.status()
                except DeviceError:
                    raise PullNotRecorded("FIRE was not answered and the device cannot say whether it fired",
                                          unknown) from None
                if now.boot != before.boot:
                    raise PullNotRecorded("the device reset while FIRE was on its way; it may have fired",
                                          unknown) from None
                if now.fires == before.fires + 1:
                    return now.fires, now.duration_ms
                if now.fires != before.fires or attempt == 2:
                    raise lost
        raise AssertionError("unreachable")

    def _wait_fire_record(self, seq: int, boot: str, timeout: float, resets: int) -> dict[str, str]:
        """The ``!FIRED`` fields of fire ``seq`` of boot ``boot``; read again with LAST after a
        corrupt line, and once more when no record came in time."""
        deadline = time.monotonic() + timeout
        corrupt = self.corrupt_lines

        def mine(fields: dict[str, str]) -> bool:
            return fields.get("seq") == str(seq) and (not boot or fields.get("boot") == boot)

        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                reply = self.command("LAST")  # the !FIRED line may have been lost on the way
                if mine(reply.fields):
                    return reply.fields
                raise DeviceTimeout(f"no record of fire #{seq} from {self.port!r}")
            try:
                return self.wait_event("FIRED", min(remaining, 0.3), lambda e: mine(e.fields)).fields
            except DeviceTimeout:
                pass
            if self.resets_seen != resets:
                raise DeviceError(f"the device reset during fire #{seq}; its record is lost with the reset "
                                  "(check the rig before firing again)")
            if self.corrupt_lines != corrupt:  # the record may have been the garbled line
                corrupt = self.corrupt_lines
                reply = self.command("LAST")
                if mine(reply.fields):
                    return reply.fields

    # ---- plumbing ----
    def command(self, text: str, timeout: float | None = None) -> Reply:
        """Send one command and return its 200 reply; other codes raise CommandRefused.

        What arrived before is read first (events kept). A reply is taken only with this
        command's tag. 402 with the tag (the line was damaged, not run) sends it again; a
        lost reply sends a repeatable command (not FIRE, not SELFTEST) once more.
        """
        name = text.split()[0].upper()
        wait = self.timeout if timeout is None else timeout
        noise = self.link.noise()
        resends = 2
        lost_once = name not in _REPEATABLE
        self.link.drain()
        try:
            while True:
                tag = self.link.next_tag()
                self.link.send(text, tag)
                try:
                    reply = self.link.reply(tag, time.monotonic() + wait, text)
                except DeviceTimeout:
                    if lost_once:
                        raise
                    lost_once = True
                    continue
                if reply.code == 402 and resends:
                    resends -= 1
                    continue
                if not reply.ok:
                    raise CommandRefused(text, reply.code, reply.reason, reply.fields)
                return reply
        finally:
            self.link.report_noise(noise)

    def wait_event(self, name: str, timeout: float, match: Callable[[Event], bool] | None = None) -> Event:
        """Return (and remove) the first event ``name`` matching ``match``, reading until ``timeout``."""
        deadline = time.monotonic() + timeout
        while True:
            for i, ev in enumerate(self.events):
                if ev.name == name and (match is None or match(ev)):
                    return self.events.pop(i)
            item = self.link.read_item(deadline, f"event {name}")
            if isinstance(item, Event):
                self._note_event(item)
            elif item is not None:
                self.link.skip_reply(item)

    def _note_event(self, ev: Event) -> None:
        if ev.name == "BOOT" and ev.fields.get("boot", "") != self.boot:
            self.resets_seen += 1
            self.boot = ev.fields.get("boot", "")
        self.events.append(ev)

    def _check_version(self, info: DeviceInfo) -> None:
        if info.protocol != PROTOCOL_VERSION:
            raise ProtocolError(
                f"the device on {self.port!r} runs firmware {info.firmware}, which speaks protocol {info.protocol}; "
                f"this sawbench speaks protocol {PROTOCOL_VERSION}: {FIRMWARE_HINT}")

    def _handshake(self, timeout: float) -> None:
        """Drop start-up noise, then HELLO every 0.25 s until it is answered or ``timeout`` passes.

        An Uno resets when its port is opened, and its bootloader swallows what arrives
        for a while: a single HELLO would be lost. Each HELLO has its own tag, so a late
        answer to an earlier one is recognised; firmware of protocol 2 echoes the tag as
        a HELLO token (``echo=#N``), so an old board is named and refused, not timed out.
        """
        deadline = time.monotonic() + timeout
        self.link.reset_input()
        tags: set[int] = set()
        next_send = 0.0
        while True:
            now = time.monotonic()
            if now >= deadline:
                raise DeviceTimeout(f"no answer to HELLO from {self.port!r} within {timeout:g} s "
                                    "(is it the impulse applicator, at 115200 baud?)")
            if now >= next_send:
                tag = self.link.next_tag()
                tags.add(tag)
                self.link.send("HELLO", tag)
                next_send = now + HELLO_INTERVAL_S
            try:
                item = self.link.read_item(min(deadline, next_send), "HELLO")
            except DeviceTimeout:
                continue
            if not isinstance(item, Reply):
                continue  # boot banner, events, a partial line from before the reset
            echo = item.fields.get("echo", "")
            if item.tag not in tags and not (echo.startswith("#") and echo[1:].isdigit() and int(echo[1:]) in tags):
                continue
            if not item.ok:
                raise CommandRefused("HELLO", item.code, item.reason, item.fields)
            info = DeviceInfo.from_fields(item.fields)
            self._check_version(info)
            self.info = info
            self.boot = info.boot
            self.events.clear()
            self.link.answered(item.tag)  # the other HELLOs may still be answered: late, and ours
            return
