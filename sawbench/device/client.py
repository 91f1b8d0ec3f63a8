"""pyserial client for the impulse applicator.

Typical use::

    with ImpulseApplicator.open("/dev/ttyACM0") as dev:
        dev.arm()
        result = dev.fire(300)
        print(result.duration_ms_measured, result.peak_force_n)

Every read has a deadline, so no call can hang: a silent device raises
:class:`DeviceTimeout`, an unplugged one :class:`DeviceDisconnected`, a corrupted line
:class:`ProtocolError`, and a refused command :class:`CommandRefused`.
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

    # ---- lifetime ----
    @classmethod
    def open(cls, port: str, *, timeout: float = 1.0, handshake_timeout: float = 3.0,
             serial_factory: Callable[[str, float], Any] | None = None) -> "ImpulseApplicator":
        """Open ``port`` and shake hands (HELLO); raises DeviceError on failure."""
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
            self.disarm()  # leave the rig safe, whatever happened
        except DeviceError:
            pass
        self.close()

    # ---- commands ----
    def hello(self) -> DeviceInfo:
        """HELLO: protocol and firmware versions, duration limits, reset cause."""
        info = DeviceInfo.from_fields(self.command("HELLO").fields)
        if info.protocol != PROTOCOL_VERSION:
            raise ProtocolError(f"device speaks protocol {info.protocol}, this client speaks {PROTOCOL_VERSION}")
        self.info = info
        return info

    def status(self) -> Status:
        """STATUS: state, inputs, outputs, duration, fault."""
        return Status.from_fields(self.command("STATUS").fields)

    def arm(self) -> None:
        """ARM (needs the key switch ON and no e-stop)."""
        self.command("ARM")

    def disarm(self) -> None:
        """DISARM: back to SAFE from any state (aborts a fire, acknowledges e-stop/fault)."""
        self.command("DISARM")

    def set_duration(self, duration_ms: int) -> None:
        """SET DURATION_MS; the device refuses values outside its limits (CommandRefused 422)."""
        self.command(f"SET DURATION_MS {int(duration_ms)}")

    def tare(self) -> None:
        """TARE the load cell (average of the next 8 samples becomes zero)."""
        self.command("TARE")

    def set_load_cell_calibration(self, counts_per_newton: int) -> None:
        self.command(f"SET LC_CAL {int(counts_per_newton)}")

    def fire(self, duration_ms: int | None = None, *, arm: bool = False, timeout: float | None = None) -> FireResult:
        """Fire once and wait for the device's measurement.

        ``duration_ms`` (if given) is set first; ``arm=True`` arms first. Raises
        :class:`FireAborted` (with ``.result``) if the pull was cut short.
        """
        if duration_ms is not None:
            self.set_duration(duration_ms)
        if arm:
            self.arm()
        self.events = [e for e in self.events if e.name != "FIRED"]
        reply = self.command("FIRE")
        seq = int(reply.fields.get("seq", "0"))
        pull_s = int(reply.fields.get("dur_ms", "1000")) / 1000.0
        wait = timeout if timeout is not None else pull_s + FIRE_OVERHEAD_S + 3.0
        event = self.wait_event("FIRED", wait, lambda e: e.fields.get("seq") == str(seq))
        result = FireResult.from_fields(event.fields)
        if result.aborted:
            raise FireAborted(result)
        return result

    # ---- plumbing ----
    def command(self, text: str, timeout: float | None = None) -> Reply:
        """Send one command and return its 200 reply; other codes raise CommandRefused."""
        self._write(frame(text))
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            item = parse_line(self._readline(deadline, text))
            if isinstance(item, Event):
                self.events.append(item)
                continue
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
            item = parse_line(self._readline(deadline, f"event {name}"))
            if isinstance(item, Event):
                self.events.append(item)
            else:
                raise ProtocolError(f"unexpected reply while waiting for {name}: {item}")

    def _handshake(self, timeout: float) -> None:
        """Drop start-up noise (a board may reset on open), then HELLO until it answers."""
        deadline = time.monotonic() + timeout
        try:
            self._ser.reset_input_buffer()
        except Exception as exc:
            raise DeviceDisconnected(f"serial port {self.port!r} failed: {exc}") from None
        self._write(frame("HELLO"))
        while True:
            try:
                item = parse_line(self._readline(deadline, "HELLO"))
            except ProtocolError:
                continue  # partial line from before we opened the port
            except DeviceTimeout:
                raise DeviceTimeout(f"no answer to HELLO from {self.port!r} within {timeout:g} s "
                                    "(is it the impulse applicator, at 115200 baud?)") from None
            if isinstance(item, Reply):
                if not item.ok:
                    raise CommandRefused("HELLO", item.code, item.reason, item.fields)
                info = DeviceInfo.from_fields(item.fields)
                if info.protocol != PROTOCOL_VERSION:
                    raise ProtocolError(
                        f"device speaks protocol {info.protocol}, this client speaks {PROTOCOL_VERSION}")
                self.info = info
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
