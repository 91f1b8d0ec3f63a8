"""The Python client against the REAL AVR firmware running under simavr (pty)."""
from __future__ import annotations

import time

import pytest

from sawbench.device.protocol import crc16, parse_line
from sawbench.device import (
    CommandRefused,
    DeviceDisconnected,
    DeviceTimeout,
    FireAborted,
    ImpulseApplicator,
    ProtocolError,
)

from .conftest import EDGE_LATENCY_US, LIVENESS_S, after_release, connect


def key_cycle(emulator):
    emulator.key(False)
    emulator.wait_sim(40)
    emulator.key(True)
    emulator.wait_sim(40)


def test_hello_and_status(emulated_device):
    with connect(emulated_device) as dev:
        assert dev.info.protocol == 3
        assert (dev.info.min_duration_ms, dev.info.max_duration_ms) == (50, 1000)
        st = dev.status()
        assert st.state == "SAFE" and st.key_on and not st.estop
        assert not st.hold and not st.couple


def test_fire_300ms_is_exact_in_ticks_and_wall_time(emulator):
    with connect(emulator.port) as dev:
        dev.arm()
        t0 = time.monotonic()
        result = dev.fire(300)
        wall = time.monotonic() - t0
    assert result.abort is None and result.requested_ms == 300
    assert abs(result.ticks - 300) <= 1
    assert result.decouple_ms - result.release_ms == result.ticks
    assert result.readback_ok
    fields = result.record_fields()
    # without a load cell nothing is "measured": commanded and MCU values only, and why
    assert result.peak_force_n is None and result.measured_duration_ms is None
    assert set(fields) == {"commanded_duration_ms", "mcu_edge_interval_ms", "not_measured_reason"}
    assert "load cell" in fields["not_measured_reason"]
    # the MCU's timing of its own output edges, at the timer's 4 µs resolution
    assert fields["mcu_edge_interval_ms"] == pytest.approx(300.0, abs=0.02)
    edges = emulator.wait_edges(4)
    hold_on = next(e for e in edges if e.channel == "HOLD" and e.value == 1)
    couple_off = next(e for e in edges if e.channel == "COUPLE" and e.value == 0)
    assert abs((couple_off.sim_us - hold_on.sim_us) - 300_000) <= 1000  # simulated pins
    # Throttled to real time: the simulation never runs ahead of the wall clock (on a loaded
    # host it falls behind, and catches up as fast as it can).
    for e in edges:
        assert e.wall_us >= e.true_us - 1000, e
    assert wall > 0


def test_fire_without_arm_is_refused_and_nothing_moves(emulator):
    with connect(emulator.port) as dev:
        with pytest.raises(CommandRefused) as info:
            dev.fire(300)
        assert info.value.code == 425
        assert dev.status().state == "SAFE"
    assert emulator.edges() == []


def test_duration_outside_limits_is_refused(emulated_device):
    with connect(emulated_device) as dev:
        for bad in (10, 49, 1001, 5000):
            with pytest.raises(CommandRefused) as info:
                dev.set_duration(bad)
            assert info.value.code == 422 and info.value.fields["max"] == "1000"
            assert info.value.fields["key"] == "DURATION_MS"
        assert dev.status().duration_ms == 300


def test_arm_needs_key(emulator):
    emulator.key(False)
    emulator.wait_sim(50)
    with connect(emulator.port) as dev:
        with pytest.raises(CommandRefused) as info:
            dev.arm()
        assert info.value.code == 424


def test_estop_during_fire_aborts_and_latches(emulator):
    with connect(emulator.port) as dev:
        dev.set_duration(1000)
        dev.arm()
        dev.command("FIRE")
        emulator.wait_sim(300)
        emulator.estop(True)
        ev = dev.wait_event("FIRED", LIVENESS_S)
        assert ev.fields["abort"] == "ESTOP"
        assert 0 < int(ev.fields["ticks"]) < 1000
        st = dev.status()
        assert st.state == "ESTOP" and not st.hold and not st.couple
        with pytest.raises(CommandRefused) as info:
            dev.arm()
        assert info.value.code == 423
        emulator.estop(False)
        emulator.wait_sim(200)
        with pytest.raises(CommandRefused):
            dev.disarm()  # DISARM does not leave ESTOP ...
        key_cycle(emulator)  # ... turning the key OFF and ON does
        assert dev.status().state == "SAFE"
    edges = emulator.edges()
    assert edges[-1].channel in ("HOLD", "COUPLE") and edges[-1].value == 0
    assert [e.value for e in edges if e.channel == "HOLD"] == [1, 0]


def test_fire_aborted_by_key_raises_with_result(emulator):
    with connect(emulator.port) as dev:
        dev.set_duration(800)
        dev.arm()
        emulator.wait_sim(150)  # COUPLE settled: release follows FIRE on the next tick
        dev.command("FIRE")
        emulator.wait_sim(350)
        emulator.key(False)
        ev = dev.wait_event("FIRED", LIVENESS_S)
    assert ev.fields["abort"] == "KEY"
    assert 300 < int(ev.fields["ticks"]) < 800
    assert int(ev.fields["applied_us"]) == pytest.approx(1000 * int(ev.fields["ticks"]), abs=EDGE_LATENCY_US)


def test_fire_aborted_raises_fire_aborted(emulator):
    with connect(emulator.port) as dev:
        dev.arm()
        emulator.estop(True)  # e-stop already pressed: FIRE is refused outright
        with pytest.raises(CommandRefused) as info:
            dev.fire(300)
        assert info.value.code == 423
        emulator.estop(False)
        emulator.wait_sim(150)
        key_cycle(emulator)
        dev.arm()
        stopper = after_release(emulator, 250, lambda: emulator.estop(True))  # 250 ms into the pull
        with pytest.raises(FireAborted) as aborted:
            dev.fire(900)
        stopper.join()
        assert aborted.value.result.abort == "ESTOP"
        assert aborted.value.result.edge_interval_ms < 900


def test_timeout_when_device_hangs(emulator):
    with connect(emulator.port, timeout=0.5) as dev:
        emulator.pause()
        t0 = time.monotonic()
        with pytest.raises(DeviceTimeout):
            dev.status()
        assert time.monotonic() - t0 < 10.0  # bounded, not hung
        emulator.resume()
        emulator.wait_sim(100)
        dev.timeout = LIVENESS_S / 4
        assert dev.status().state == "SAFE"  # the late answers to the lost STATUS are skipped (ours, not noise)


def test_unplugged_device(emulator):
    dev = connect(emulator.port, timeout=1.0)
    emulator.unplug()
    t0 = time.monotonic()
    with pytest.raises((DeviceDisconnected, DeviceTimeout)) as info:
        dev.status()
        dev.status()
    assert isinstance(info.value, DeviceDisconnected)
    assert time.monotonic() - t0 < 10.0  # bounded, not hung
    dev.close()
    with pytest.raises(DeviceDisconnected):
        ImpulseApplicator.open(emulator.port)


def test_garbled_line_is_skipped(emulator):
    with connect(emulator.port) as dev:
        emulator.inject("ZZ garbage without checksum")
        assert dev.status().state == "SAFE"
        assert dev.corrupt_lines == 1


def test_bad_checksum_reply_is_skipped_and_asked_again(emulator):
    with connect(emulator.port, timeout=1.0) as dev:  # how long a lost reply is waited for
        emulator.corrupt_next_line()
        assert dev.status().state == "SAFE"  # the corrupted reply was dropped, STATUS sent again
        assert dev.corrupt_lines == 1
        with pytest.raises(ProtocolError, match="bad checksum"):
            parse_line(b"200 OK state=SAFF*" + b"%04X" % crc16(b"200 OK state=SAFE"))


def test_device_rejects_bad_host_checksum(emulated_device):
    with connect(emulated_device) as dev:
        dev.link.write(b"\nARM #9*0000\n")
        reply = dev.link.reply(9, time.monotonic() + LIVENESS_S, "ARM")
        assert (reply.code, reply.reason, reply.tag) == (402, "BAD_CHECKSUM", 9)  # refused, with its tag
        assert dev.status().state == "SAFE"


def test_watchdog_resets_to_safe(emulator):
    with connect(emulator.port) as dev:
        dev.arm()
        assert dev.status().couple
        dev.command("SELFTEST WDT")
        boot = dev.wait_event("BOOT", LIVENESS_S)
        assert boot.fields["reset"] == "WATCHDOG"
        st = dev.status()
        assert st.state == "SAFE" and not st.couple and st.reset_cause == "WATCHDOG"
    assert [e.value for e in emulator.edges() if e.channel == "COUPLE"] == [1, 0]


def test_fire_button_long_press_arms_then_fires(emulator):
    with connect(emulator.port) as dev:
        emulator.button(True)
        emulator.wait_sim(2300)
        emulator.button(False)
        assert dev.status().state == "ARMED"
        emulator.wait_sim(200)
        emulator.button(True)
        ev = dev.wait_event("FIRED", LIVENESS_S)
        emulator.button(False)
        assert ev.fields["abort"] == "NONE" and ev.fields["ticks"] == "300"


def test_load_cell_measures_force(emulator_hx711):
    emulator_hx711.load(98.1)
    with connect(emulator_hx711.port) as dev:
        emulator_hx711.wait_sim(100)
        dev.set_load_cell_calibration(1000)  # the bridge's HX711 gives 1000 counts per newton
        dev.tare()
        emulator_hx711.wait_sim(200)
        assert dev.status().force_n == pytest.approx(0.0, abs=0.05)
        result = dev.fire(300, arm=True)  # tares again right before the fire
    assert result.measured and result.tared and result.calibrated and result.load_cell_live
    assert result.peak_force_n == pytest.approx(98.1, abs=0.05)
    assert result.mean_force_n == pytest.approx(98.1, abs=0.05)
    assert result.load_onset_ms is not None and result.load_onset_ms <= 13  # 80 Hz sampling
    assert 287 <= result.load_end_ms <= 300
    # onset .. end plus one sample period: the pull's length within the 12.5 ms sampling
    assert result.measured_duration_ms == pytest.approx(300, abs=12.5)
    assert result.impulse_ns == pytest.approx(98.1 * 0.3, rel=0.06)
    fields = result.record_fields()
    assert fields["measured_force_n"] == pytest.approx(98.1, abs=0.05) and "not_measured_reason" not in fields
