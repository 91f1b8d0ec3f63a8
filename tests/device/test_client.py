"""Client behaviour against scripted serial ports: reset on open, tags, stale replies, garbage,
lost replies, fire records."""
from __future__ import annotations

import pytest

from sawbench.device import (
    CommandRefused,
    DeviceError,
    DeviceTimeout,
    FireResult,
    ImpulseApplicator,
    ProtocolError,
    PullNotRecorded,
)

from .scripted import HELLO, STATUS, Board, corrupt, fields, fired, line

HELLO_FIELDS = HELLO[len("200 OK tag={tag}"):]


def open_board(board, **kw):
    return ImpulseApplicator.open("fake", serial_factory=lambda port, t: board, **kw)


def test_handshake_repeats_hello_through_the_bootloader():
    board = Board(bootloader_s=1.5)  # a stock Uno after its DTR reset
    dev = open_board(board)
    assert dev.info.protocol == 3 and dev.boot == "00A1"
    assert board.sent and all(s == "HELLO" for s in board.sent)
    assert len(set(board.tags)) == len(board.tags)  # every HELLO its own tag


def test_handshake_gives_up_at_its_deadline():
    with pytest.raises(DeviceTimeout, match="HELLO"):
        open_board(Board(bootloader_s=60), handshake_timeout=0.6)


def test_default_handshake_deadline_covers_an_uno_bootloader():
    import inspect

    assert inspect.signature(ImpulseApplicator.open).parameters["handshake_timeout"].default >= 4.5


def test_firmware_of_protocol_2_is_named_and_refused():
    # protocol-2 firmware takes the tag for a HELLO token and echoes it; it knows no tag=
    def v2_hello(board, tag, text):
        return line(f"200 OK proto=2 fw=2.0.0 dev=impulse-applicator min_ms=50 max_ms=1000 tick_us=1000 "
                    f"reset=UNKNOWN lc=0 cal=0 bod_mv=4300 boot=00A1 echo=#{tag}")

    with pytest.raises(ProtocolError) as info:
        open_board(Board(on={"HELLO": v2_hello}), handshake_timeout=2.0)
    msg = str(info.value)
    assert "firmware 2.0.0" in msg and "protocol 2" in msg and "protocol 3" in msg and "flash" in msg


def test_each_command_starts_with_a_newline_and_carries_a_tag():
    board = Board()
    dev = open_board(board)
    sent = []
    board_write = board.write
    board.write = lambda data: (sent.append(data), board_write(data))
    dev.status()
    assert sent[0].startswith(b"\nSTATUS #") and sent[0].endswith(b"\n")


def test_stale_replies_and_garbage_are_skipped_and_reported():
    # what 10 kB of a modem probe leave behind: error replies to lines that were not ours
    board = Board()
    noise = []
    dev = open_board(board, on_noise=noise.append)
    stale = b"".join(line(f"{code} {name} state=SAFE") for code, name in
                     [(403, "LINE_TOO_LONG"), (400, "UNKNOWN_COMMAND")] * 20)
    board.rx += stale + b"\x00\xff garbage without a line end" + line("!STATE state=SAFE cause=KEY")
    for _ in range(3):
        assert dev.status().state == "SAFE"
    assert dev.link.stale_replies == 40
    assert dev.link.garbage_bytes >= len(b"\x00\xff garbage without a line end")
    assert any(e.name == "STATE" and e.fields["cause"] == "KEY" for e in dev.events)  # the event is kept
    assert len(noise) == 1 and "40 stale replies" in noise[0] and "fake" in noise[0]


def test_a_reply_behind_garbage_on_its_line_is_recovered():
    noise = b"AT\x13\x11xx"
    board = Board(on={"STATUS": lambda b, tag, text: noise + line(STATUS.format(tag=tag, fires=2, state="SAFE"))})
    dev = open_board(board)
    assert dev.status().fires == 2
    assert board.sent.count("STATUS") == 1 and dev.link.garbage_bytes == len(noise)


def test_late_hello_answers_are_not_taken_as_replies():
    board = Board()
    dev = open_board(board)
    tag = board.tags[-1]
    board.rx += line(f"200 OK tag={tag} proto=3 fw=3.0.0 dev=x min_ms=50 max_ms=1000 tick_us=1000 reset=UNKNOWN "
                     "lc=0 boot=00A1")
    st = dev.status()
    assert st.state == "SAFE" and st.fires == 0


def test_corrupt_line_is_skipped():
    board = Board()
    dev = open_board(board)
    board.rx += corrupt(line("!STATE state=ARMED cause=CMD")) + b"ZZ no checksum\r\n"
    assert dev.status().state == "SAFE"
    assert dev.corrupt_lines == 2


def test_a_damaged_command_is_sent_again():
    # 402 with our tag: the device got our line damaged and did not run it
    board = Board(on={"ARM": ["402 BAD_CHECKSUM tag={tag} state=SAFE", "200 OK tag={tag} state=ARMED"]})
    dev = open_board(board)
    dev.arm()
    assert board.sent.count("ARM") == 2


def test_a_repeatable_command_whose_reply_was_lost_is_sent_again():
    board = Board(on={"STATUS": [None, STATUS.replace("fires={fires}", "fires=4").replace("state={state}",
                                                                                          "state=SAFE")]})
    dev = open_board(board, timeout=0.3)
    assert dev.status().fires == 4
    assert board.sent.count("STATUS") == 2


def test_fire_whose_reply_was_lost_is_not_fired_again():
    board = Board(on={"FIRE": lambda b, tag, text: b.fire(tag, reply=False) or b""})
    dev = open_board(board, timeout=0.3)
    result = dev.fire(timeout=2.0)
    assert result.seq == 1 and board.fires == 1
    assert board.sent.count("FIRE") == 1  # STATUS said it fired


def test_fire_that_never_reached_the_device_is_sent_once_more():
    calls = []

    def flaky(board, tag, text):
        calls.append(tag)
        if len(calls) == 1:
            return b""  # the line was lost: nothing happened
        board.fire(tag)
        return b""

    board = Board(on={"FIRE": flaky})
    dev = open_board(board, timeout=0.3)
    result = dev.fire(timeout=2.0)
    assert result.seq == 1 and board.fires == 1 and len(calls) == 2


def test_corrupt_fire_record_is_read_again_with_last():
    def fire_corrupt(board, tag, text):
        board.fires += 1
        return line(f"200 OK tag={tag} state=FIRING dur_ms=300 seq=1 boot=00A1") + corrupt(line(fired(seq=1)))

    board = Board(on={"FIRE": fire_corrupt})
    dev = open_board(board)
    result = dev.fire(timeout=2.0)
    assert result.seq == 1 and result.ticks == 300
    assert "LAST" in board.sent


def test_a_lost_fire_record_is_read_with_last():
    board = Board(record=False)  # the !FIRED line never arrives
    dev = open_board(board)
    result = dev.fire(timeout=0.6)
    assert result.seq == 1 and board.sent[-1] == "LAST"


def test_record_of_another_boot_is_not_accepted():
    board = Board(on={"FIRE": lambda b, tag, text: line(f"200 OK tag={tag} state=FIRING dur_ms=300 seq=1 boot=00A1")
                      + line(fired(seq=1, boot="7777")),
                      "LAST": "200 OK tag={tag} boot=00A1 seq=0"})
    dev = open_board(board)
    with pytest.raises(PullNotRecorded) as info:
        dev.fire(timeout=0.8)
    assert info.value.pull["seq"] == 1 and info.value.pull["fired_at"]


def test_reset_during_fire_keeps_what_is_known_of_the_pull():
    board = Board(on={
        "FIRE": lambda b, tag, text: line(f"200 OK tag={tag} state=FIRING dur_ms=300 seq=1 boot=00A1")
        + line("!BOOT proto=3 fw=3.0.0 reset=WATCHDOG boot=00A2"),
    })
    dev = open_board(board)
    with pytest.raises(PullNotRecorded, match="reset during fire #1") as info:
        dev.fire(timeout=2.0)
    pull = info.value.pull
    assert (pull["seq"], pull["boot"], pull["requested_ms"], pull["fields"]) == (1, "00A1", 300, None)
    assert isinstance(info.value, DeviceError)


def test_an_inconsistent_record_is_not_used_but_kept():
    bad = fired(seq=1, ticks=0)
    board = Board(on={"FIRE": lambda b, tag, text: line(f"200 OK tag={tag} state=FIRING dur_ms=300 seq=1 "
                                                        "boot=00A1") + line(bad)})
    dev = open_board(board)
    with pytest.raises(PullNotRecorded, match="inconsistent") as info:
        dev.fire(timeout=2.0)
    assert info.value.pull["fields"] == fields(bad)


def test_refusal_names_the_setting_and_its_range():
    board = Board(on={"SET": "422 OUT_OF_RANGE tag={tag} state=SAFE key=LC_CAL min=-10000000 max=10000000"})
    dev = open_board(board)
    with pytest.raises(CommandRefused) as info:
        dev.set_load_cell_calibration(20_000_000)
    assert info.value.code == 422 and "counts per newton" in str(info.value) and "duration" not in str(info.value)
    board.on["SET"] = "422 OUT_OF_RANGE tag={tag} state=SAFE key=DURATION_MS min=50 max=1000"
    with pytest.raises(CommandRefused, match="from 50 to 1000 ms"):
        dev.set_duration(5000)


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


def test_a_late_answer_to_an_earlier_hello_is_not_reported_as_noise():
    """A board that boots slowly answers two of the handshake's HELLOs; the second answer
    arrives after the handshake took the first, and is ours: no warning, nothing counted.
    A reply to a line of nobody's (another program on the port) still is."""
    held: list[int] = []

    def slow_hello(board, tag, text):
        if not held:
            held.append(tag)  # the first HELLO is answered only after the second
            return b""
        return line(f"200 OK tag={tag}" + HELLO_FIELDS) + line(f"200 OK tag={held[0]}" + HELLO_FIELDS)

    messages: list[str] = []
    board = Board(on={"HELLO": slow_hello})
    dev = open_board(board, on_noise=messages.append)
    assert board.sent.count("HELLO") == 2
    assert dev.status().fires == 0
    assert messages == [] and dev.link.stale_replies == 0
    board.rx += line("200 OK tag=77 state=SAFE")  # nobody's
    dev.status()
    assert dev.link.stale_replies == 1 and len(messages) == 1 and "1 stale replies" in messages[0]


def test_a_reply_given_up_on_and_arriving_late_is_not_reported_as_noise():
    """A STATUS whose reply did not come in time is sent again; the first reply then arrives
    after all, ahead of the second. It answers our own line: skipped, not counted."""
    held: list[int] = []

    def slow_status(board, tag, text):
        if not held:
            held.append(tag)
            return b""
        return b"".join(line(STATUS.format(tag=t, fires=0, state="SAFE")) for t in (held[0], tag))

    messages: list[str] = []
    board = Board(on={"STATUS": slow_status})
    dev = open_board(board, on_noise=messages.append, timeout=0.3)
    assert dev.status().state == "SAFE"
    assert board.sent.count("STATUS") == 2
    assert messages == [] and dev.link.stale_replies == 0
