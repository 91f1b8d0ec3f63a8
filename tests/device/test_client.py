"""Client behaviour against scripted serial ports: reset on open, corrupt lines, fire records."""
from __future__ import annotations

import time

import pytest

from sawbench.device import DeviceError, FireResult, ImpulseApplicator, ProtocolError
from sawbench.device.protocol import crc16


def line(payload: str) -> bytes:
    return payload.encode() + b"*%04X\r\n" % crc16(payload.encode())


def corrupt(raw: bytes) -> bytes:
    """The same line with one bit flipped in its third byte (as the simavr bridge does)."""
    b = bytearray(raw)
    b[2] ^= 0x01
    return bytes(b)


HELLO = ("200 OK proto=2 fw=2.0.0 dev=x min_ms=50 max_ms=1000 tick_us=1000 reset=UNKNOWN lc=0 cal=0 bod_mv=4300 "
         "boot=00A1")
STATUS = ("200 OK state=SAFE dur_ms=300 key=1 estop=0 hold=0 couple=0 fault=NONE fires={fires} uptime_ms=5 "
          "reset=UNKNOWN lc=0 force_cn=-1 cal=0 tare=0 taring=0 hold_fb=1 couple_fb=1 bod_mv=4300 boot=00A1")


def fired(seq=1, ticks=300, abort="NONE", rb=1, lc=0, cal=0, tare=0, boot="00A1", peak=-1, mean=-1, onset=-1,
          end=-1, imp=-1, n=0):
    return (f"!FIRED boot={boot} seq={seq} dur_ms=300 ticks={ticks} applied_us={ticks * 1000} release_ms=1000 "
            f"decouple_ms={1000 + ticks} abort={abort} rb={rb} lc={lc} cal={cal} tare={tare} peak_cn={peak} "
            f"mean_cn={mean} onset_ms={onset} end_ms={end} impulse_mns={imp} n={n}")


def fields(payload: str) -> dict[str, str]:
    return dict(tok.split("=", 1) for tok in payload.split() if "=" in tok)


class Board:
    """A scripted board. ``bootloader_s``: after opening, input is swallowed this long (DTR reset)."""

    def __init__(self, bootloader_s: float = 0.0, on=None):
        self.timeout = 0.1
        self.rx = bytearray()
        self.sent: list[str] = []
        self.opened = time.monotonic()
        self.bootloader_s = bootloader_s
        self.on = on or {}
        self.fires = 0

    @property
    def in_waiting(self):
        return len(self.rx)

    def reset_input_buffer(self):
        self.rx.clear()

    def write(self, data):
        if time.monotonic() - self.opened < self.bootloader_s:
            return  # Optiboot swallows it
        text = data.split(b"*")[0].decode()
        self.sent.append(text)
        cmd = text.split()[0]
        if cmd == "HELLO":
            self.rx += line(HELLO + f" echo={text.split()[1]}")
        elif cmd in self.on:
            out = self.on[cmd]
            self.rx += out.pop(0) if isinstance(out, list) else out
        elif cmd == "STATUS":
            self.rx += line(STATUS.format(fires=self.fires))
        else:
            self.rx += line("200 OK state=SAFE")

    def flush(self):
        pass

    def read(self, n):
        if not self.rx:
            time.sleep(min(self.timeout, 0.02))
            return b""
        out = bytes(self.rx[:n])
        del self.rx[:n]
        return out

    def close(self):
        pass


def open_board(board, **kw):
    return ImpulseApplicator.open("fake", serial_factory=lambda port, t: board, **kw)


def test_handshake_repeats_hello_through_the_bootloader():
    board = Board(bootloader_s=1.5)  # a stock Uno after its DTR reset
    dev = open_board(board)
    assert dev.info.protocol == 2 and dev.boot == "00A1"
    assert len(board.sent) >= 1 and board.sent[0].startswith("HELLO")


def test_handshake_gives_up_at_its_deadline():
    from sawbench.device import DeviceTimeout

    with pytest.raises(DeviceTimeout, match="HELLO"):
        open_board(Board(bootloader_s=60), handshake_timeout=0.6)


def test_default_handshake_deadline_covers_an_uno_bootloader():
    import inspect

    assert inspect.signature(ImpulseApplicator.open).parameters["handshake_timeout"].default >= 4.0


def test_late_hello_answers_are_not_taken_as_replies():
    board = Board()
    dev = open_board(board)
    # two more answers to earlier HELLOs arrive late, just before the STATUS reply
    board.rx += line(HELLO + " echo=2") + line(HELLO + " echo=3")
    st = dev.status()
    assert st.state == "SAFE" and st.fires == 0


def test_corrupt_line_is_skipped():
    board = Board()
    dev = open_board(board)
    board.rx += corrupt(line("!STATE state=ARMED cause=CMD")) + b"ZZ no checksum\r\n"
    assert dev.status().state == "SAFE"
    assert dev.corrupt_lines == 2


def test_read_only_command_is_resent_when_its_reply_was_corrupt():
    board = Board(on={"STATUS": [corrupt(line(STATUS.format(fires=0))), line(STATUS.format(fires=4))]})
    dev = open_board(board, timeout=0.3)
    assert dev.status().fires == 4
    assert board.sent.count("STATUS") == 2


def test_corrupt_fire_record_is_read_again_with_last():
    record = fired(seq=1)
    board = Board(on={
        "FIRE": line("200 OK state=FIRING dur_ms=300 seq=1 boot=00A1") + corrupt(line(record)),
        "LAST": line("200 OK" + record[len("!FIRED"):]),
    })
    dev = open_board(board)
    result = dev.fire(timeout=2.0)
    assert result.seq == 1 and result.ticks == 300
    assert "LAST" in board.sent


def test_record_of_another_boot_is_not_accepted():
    board = Board(on={
        "FIRE": line("200 OK state=FIRING dur_ms=300 seq=1 boot=00A1") + line(fired(seq=1, boot="7777")),
    })
    dev = open_board(board)
    from sawbench.device import DeviceTimeout

    with pytest.raises(DeviceTimeout):
        dev.fire(timeout=0.8)


def test_reset_during_fire_is_an_error_not_a_record():
    board = Board(on={
        "FIRE": line("200 OK state=FIRING dur_ms=300 seq=1 boot=00A1")
        + line("!BOOT proto=2 fw=2.0.0 reset=WATCHDOG boot=00A2"),
    })
    dev = open_board(board)
    with pytest.raises(DeviceError, match="reset during fire #1"):
        dev.fire(timeout=2.0)


def test_complete_fire_with_wrong_ticks_is_rejected():
    # the record defect 4 produced: "complete" with 0 ticks while the pull was still on
    with pytest.raises(ProtocolError, match="inconsistent"):
        FireResult.from_fields(fields(fired(seq=2, ticks=0)))


def test_mcu_timing_alone_is_not_a_measurement():
    r = FireResult.from_fields(fields(fired()))
    assert r.requested_ms == 300 and r.edge_interval_ms == 300.0
    assert not r.measured and r.measured_duration_ms is None and r.peak_force_n is None
    rec = r.record_fields()
    assert rec == {"commanded_duration_ms": 300.0, "mcu_edge_interval_ms": 300.0,
                   "not_measured_reason": "no live load cell through the pull"}


@pytest.mark.parametrize("kw, reason", [
    (dict(rb=0), "read-back"),
    (dict(lc=0, cal=1, tare=1), "no live load cell"),
    (dict(lc=1, cal=0, tare=1), "not calibrated"),
    (dict(lc=1, cal=1, tare=0), "not tared"),
    (dict(lc=1, cal=1, tare=1, peak=10, mean=-1, onset=-1, end=-1, imp=1, n=60), "did not pull"),
])
def test_each_missing_condition_names_its_reason(kw, reason):
    base = dict(lc=1, cal=1, tare=1, peak=9810, mean=9810, onset=10, end=298, imp=28000, n=64)
    base.update(kw)
    r = FireResult.from_fields(fields(fired(**base)))
    assert not r.measured and reason in r.not_measured_reason
    assert "measured_force_n" not in r.record_fields() and "measured_duration_ms" not in r.record_fields()


def test_load_cell_values_when_everything_holds():
    # 64 samples over the 300 ms pull + 500 ms dwell: 12.5 ms period
    r = FireResult.from_fields(fields(fired(lc=1, cal=1, tare=1, peak=9810, mean=9805, onset=10, end=298,
                                            imp=28432, n=64)))
    assert r.measured
    assert r.measured_duration_ms == pytest.approx(298 - 10 + 800 / 64)
    assert r.peak_force_n == 98.10 and r.mean_force_n == 98.05 and r.impulse_ns == pytest.approx(28.432)
    rec = r.record_fields()
    assert rec["measured_force_n"] == 98.10 and rec["load_onset_ms"] == 10 and rec["load_end_ms"] == 298
    assert "not_measured_reason" not in rec
