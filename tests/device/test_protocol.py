"""Protocol framing and client error handling, without any device (fake serial port)."""
from __future__ import annotations

import time

import pytest

from sawbench.device import (
    CommandRefused,
    DeviceDisconnected,
    DeviceError,
    DeviceTimeout,
    ImpulseApplicator,
    ProtocolError,
)
from sawbench.device.protocol import Event, Reply, crc16, frame, parse_line
from sawbench.errors import SawbenchError


def line(payload: str) -> bytes:
    return payload.encode() + b"*%04X\r\n" % crc16(payload.encode())


def test_crc_matches_firmware_vector():
    assert crc16(b"123456789") == 0x29B1  # same vector as the firmware host tests
    assert frame("STATUS") == b"STATUS*%04X\n" % crc16(b"STATUS")


def test_parse_reply_and_event():
    r = parse_line(line("200 OK state=ARMED"))
    assert r == Reply(200, "OK", {"state": "ARMED"})
    e = parse_line(line("!FIRED seq=1 ticks=300"))
    assert e == Event("FIRED", {"seq": "1", "ticks": "300"})


@pytest.mark.parametrize("raw", [b"200 OK\r\n", b"200 OK*12\r\n", b"\xff\xfe*0000\r\n", line("hello there"),
                                 line("")])
def test_garbled_lines_raise(raw):
    with pytest.raises(ProtocolError):
        parse_line(raw)


def test_bad_checksum_raises():
    good = line("200 OK state=SAFE")
    bad = good.replace(b"SAFE", b"SAFF")
    with pytest.raises(ProtocolError, match="bad checksum"):
        parse_line(bad)


def test_errors_are_sawbench_errors():
    assert issubclass(DeviceError, SawbenchError)
    for cls in (DeviceTimeout, DeviceDisconnected, ProtocolError, CommandRefused):
        assert issubclass(cls, DeviceError)


class FakeSerial:
    """Scripted serial port: answers HELLO, then whatever the test queues."""

    def __init__(self, replies=None, fail_on_read=False):
        self.timeout = 0.1
        self.rx = bytearray()
        self.tx = bytearray()
        self.replies = list(replies or [])
        self.fail_on_read = fail_on_read

    @property
    def in_waiting(self):
        return len(self.rx)

    def reset_input_buffer(self):
        self.rx.clear()

    def write(self, data):
        self.tx += data
        if data.startswith(b"HELLO"):
            token = data.split(b"*")[0].split()[-1].decode()
            self.rx += line("200 OK proto=2 fw=2.0.0 dev=x min_ms=50 max_ms=1000 tick_us=1000 reset=POWER lc=0 "
                            f"echo={token}")
        elif self.replies:
            self.rx += self.replies.pop(0)

    def flush(self):
        pass

    def read(self, n):
        if self.fail_on_read:
            raise OSError(5, "Input/output error")
        if not self.rx:
            time.sleep(self.timeout)
            return b""
        out = bytes(self.rx[:n])
        del self.rx[:n]
        return out

    def close(self):
        pass


def open_fake(fake, timeout=0.3):
    return ImpulseApplicator.open("fake", timeout=timeout, serial_factory=lambda port, t: fake)


def test_silent_device_times_out_quickly():
    dev = open_fake(FakeSerial(replies=[]), timeout=0.3)
    t0 = time.monotonic()
    with pytest.raises(DeviceTimeout):
        dev.status()
    assert time.monotonic() - t0 < 10.0  # bounded by the timeout, not hung (generous: shared machines)


def test_os_error_is_disconnected():
    fake = FakeSerial()
    dev = open_fake(fake)
    fake.fail_on_read = True
    with pytest.raises(DeviceDisconnected, match="unplugged"):
        dev.status()


def test_missing_port_is_disconnected():
    pytest.importorskip("serial")
    with pytest.raises(DeviceDisconnected, match="cannot open"):
        ImpulseApplicator.open("/dev/does-not-exist-sawbench")


def test_endless_line_is_garbled():
    dev = open_fake(FakeSerial(replies=[b"x" * 2000]))
    with pytest.raises(ProtocolError):
        dev.status()


def test_refusal_carries_code_and_hint():
    dev = open_fake(FakeSerial(replies=[line("425 NOT_ARMED state=SAFE")]))
    with pytest.raises(CommandRefused) as info:
        dev.command("FIRE")
    assert info.value.code == 425
    assert "arm first" in str(info.value)


def test_wrong_protocol_version_is_refused():
    class V2(FakeSerial):
        def write(self, data):
            self.rx += line("200 OK proto=3 fw=9 dev=x min_ms=50 max_ms=1000 tick_us=1000 reset=POWER lc=0 echo=1")

    with pytest.raises(ProtocolError, match="protocol 3"):
        open_fake(V2())
