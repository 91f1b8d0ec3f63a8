"""Protocol framing and client error handling, without any device (scripted serial port)."""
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
from sawbench.device.protocol import Event, Reply, crc16, frame, parse_line, recover_line
from sawbench.errors import SawbenchError

from .scripted import Board, line


def test_crc_matches_firmware_vector():
    assert crc16(b"123456789") == 0x29B1  # same vector as the firmware host tests
    assert frame("STATUS") == b"STATUS*%04X\n" % crc16(b"STATUS")


def test_frame_with_a_tag():
    assert frame("FIRE", 7) == b"FIRE #7*%04X\n" % crc16(b"FIRE #7")
    for bad in (-1, 65536):
        with pytest.raises(ValueError):
            frame("FIRE", bad)
    with pytest.raises(ValueError):
        frame("FIRE #3")  # the tag is the frame's to add


def test_parse_reply_and_event():
    r = parse_line(line("200 OK tag=12 state=ARMED"))
    assert r == Reply(200, "OK", {"tag": "12", "state": "ARMED"}) and r.tag == 12
    assert parse_line(line("200 OK state=ARMED")).tag is None
    e = parse_line(line("!FIRED seq=1 ticks=300"))
    assert e == Event("FIRED", {"seq": "1", "ticks": "300"})


@pytest.mark.parametrize("raw", [b"200 OK\r\n", b"200 OK*12\r\n", b"\xff\xfe*0000\r\n", line("hello there"),
                                 line("")])
def test_garbled_lines_raise(raw):
    with pytest.raises(ProtocolError):
        parse_line(raw)
    with pytest.raises(ProtocolError):
        recover_line(raw)


def test_bad_checksum_raises():
    good = line("200 OK state=SAFE")
    bad = good.replace(b"SAFE", b"SAFF")
    with pytest.raises(ProtocolError, match="bad checksum"):
        parse_line(bad)


@pytest.mark.parametrize("noise", [b"AT\r", b"\x00\x00\xff\xfe", b"ATZ 200 OK", b"!!", b"123 456 "])
def test_a_line_behind_noise_is_recovered(noise):
    good = line("200 OK tag=5 state=SAFE")
    item, skipped = recover_line(noise + good)
    assert item == parse_line(good) and skipped == len(noise)
    event, skipped = recover_line(noise + line("!STATE state=SAFE cause=KEY"))
    assert event.name == "STATE" and skipped == len(noise)


def test_errors_are_sawbench_errors():
    assert issubclass(DeviceError, SawbenchError)
    for cls in (DeviceTimeout, DeviceDisconnected, ProtocolError, CommandRefused):
        assert issubclass(cls, DeviceError)


def open_fake(board, timeout=0.3):
    return ImpulseApplicator.open("fake", timeout=timeout, serial_factory=lambda port, t: board)


def test_silent_device_times_out_quickly():
    board = Board()
    dev = open_fake(board)
    board.on["STATUS"] = None
    t0 = time.monotonic()
    with pytest.raises(DeviceTimeout):
        dev.status()
    assert time.monotonic() - t0 < 10.0  # bounded by the timeout, not hung (generous: shared machines)


def test_os_error_is_disconnected():
    board = Board()
    dev = open_fake(board)

    def fail(n):
        raise OSError(5, "Input/output error")
    board.read = fail
    with pytest.raises(DeviceDisconnected, match="unplugged"):
        dev.status()


def test_missing_port_is_disconnected():
    pytest.importorskip("serial")
    with pytest.raises(DeviceDisconnected, match="cannot open"):
        ImpulseApplicator.open("/dev/does-not-exist-sawbench")


def test_endless_line_is_garbage_not_a_hang():
    board = Board()
    dev = open_fake(board)
    board.rx += b"x" * 20000  # no line end: skipped in pieces, the reply behind it still read
    assert dev.status().state == "SAFE"
    assert dev.link.garbage_bytes == 20000


def test_refusal_carries_code_and_hint():
    dev = open_fake(Board(on={"FIRE": "425 NOT_ARMED tag={tag} state=SAFE"}))
    with pytest.raises(CommandRefused) as info:
        dev.command("FIRE")
    assert info.value.code == 425
    assert "arm first" in str(info.value) and "tag" not in str(info.value)


def test_power_up_interlock_is_explained():
    dev = open_fake(Board(on={"ARM": "430 KEY_CYCLE tag={tag} state=SAFE"}))
    with pytest.raises(CommandRefused, match="turn the key OFF and ON"):
        dev.arm()


def test_wrong_protocol_version_is_refused():
    hello = ("200 OK tag={tag} proto=4 fw=9.0.0 dev=x min_ms=50 max_ms=1000 tick_us=1000 reset=POWER lc=0 "
             "boot=00A1")
    with pytest.raises(ProtocolError, match="protocol 4.*protocol 3"):
        open_fake(Board(on={"HELLO": hello}))
