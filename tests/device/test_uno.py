"""The real firmware under simavr as a stock Uno sees it: DTR reset with a bootloader delay,
a resonator error, the power stage read back, a load cell that can drop out, a busy line."""
from __future__ import annotations

import threading
import time

import pytest

from sawbench.device import CommandRefused
from sawbench.device.protocol import Event, frame, parse_line
from sawbench.errors import SawbenchError

from .conftest import EDGE_LATENCY_US, LIVENESS_S, after_release, board, connect


def test_client_connects_through_the_dtr_reset_and_fires(firmware_built):
    # Optiboot ignores input for 1.5 s after the reset that opening the port causes
    with board(firmware_built, dtr_reset_ms=1500, bootloader="stock") as emu:
        with connect(emu.port) as dev:
            assert emu.resets == 1
            assert dev.info.reset_cause == "UNKNOWN"  # r2 holds garbage (WDRF|BORF): not trusted
            result = dev.fire(300, arm=True)
        assert result.abort is None and result.ticks == 300
        # every open resets the board: a second connection starts from a new boot
        with connect(emu.port) as dev2:
            assert emu.resets == 2
            assert dev2.status().fires == 0 and dev2.boot != dev.boot


def test_selftest_reset_cause_is_proven_without_a_bootloader_that_passes_it(firmware_built):
    with board(firmware_built, bootloader="stock") as emu:
        with connect(emu.port) as dev:
            dev.command("SELFTEST WDT")
            boot = dev.wait_event("BOOT", LIVENESS_S)
            assert boot.fields["reset"] == "WATCHDOG"  # from the .noinit magic, MCUSR was cleared
            assert dev.status().reset_cause == "WATCHDOG"


def test_optiboot_8_reset_cause_from_r2(firmware_built):
    with board(firmware_built, bootloader="r2") as emu:
        with connect(emu.port) as dev:
            assert dev.info.reset_cause == "POWER"


def test_arm_is_refused_without_coil_supply(firmware_built):
    with board(firmware_built) as emu:
        emu.supply(False)
        emu.wait_sim(20)
        with connect(emu.port) as dev:
            assert not dev.status().hold_drain_high
            with pytest.raises(CommandRefused) as info:
                dev.arm()
            assert info.value.code == 427
        assert emu.edges() == []


def test_open_couple_mosfet_faults(firmware_built):
    with board(firmware_built) as emu:
        emu.mosfet("COUPLE", False)
        with connect(emu.port) as dev:
            dev.arm()
            emu.wait_sim(30)
            st = dev.status()
            assert st.state == "FAULT" and st.fault == "READBACK" and not st.couple


def test_supply_cut_during_the_pull_is_not_a_measured_success(firmware_built):
    with board(firmware_built, hx711=True) as emu:
        emu.load(98.1)
        with connect(emu.port) as dev:
            dev.set_load_cell_calibration(1000)
            dev.set_duration(500)
            dev.tare()
            dev.arm()
            emu.wait_sim(150)
            cutter = after_release(emu, 200, lambda: emu.supply(False))
            result = dev.fire(tare=False)
            cutter.join()
            assert result.abort is None and result.ticks == 500  # the MCU timed its pins ...
            assert not result.readback_ok and not result.measured  # ... but nothing says the robot was pulled
            assert "read-back" in result.not_measured_reason
            fields = result.record_fields()
            assert "measured_force_n" not in fields and "measured_duration_ms" not in fields
            assert dev.status().state == "FAULT"


def test_dead_load_cell_is_recorded_as_not_measured(firmware_built):
    with board(firmware_built, hx711=True) as emu:
        emu.load(98.1)
        with connect(emu.port) as dev:
            dev.set_load_cell_calibration(1000)
            dev.set_duration(400)
            dev.tare()
            dev.arm()
            emu.wait_sim(150)
            dropper = after_release(emu, 100, lambda: emu.load_cell_dropout(True))
            result = dev.fire(tare=False)  # tared above; the HX711 dies during the pull
            dropper.join()
            assert not result.load_cell_live and not result.measured
            assert result.peak_force_n is None and "no live load cell" in result.not_measured_reason
            assert not dev.status().load_cell


def test_calibration_survives_the_reset(firmware_built):
    with board(firmware_built, hx711=True, dtr_reset_ms=300) as emu:
        with connect(emu.port) as dev:
            assert not dev.info.calibrated
            dev.set_load_cell_calibration(1234)
        with connect(emu.port) as dev:  # reset on open: restored from EEPROM
            assert emu.resets == 2
            assert dev.info.calibrated


def test_brownout_fuse_below_4v3_refuses_arm(firmware_built):
    with board(firmware_built, efuse=0xFD) as emu:  # the Uno's default, 2.7 V
        with connect(emu.port) as dev:
            assert dev.info.bod_mv == 2700
            with pytest.raises(CommandRefused) as info:
                dev.arm()
            assert info.value.code == 428
    with board(firmware_built) as emu:  # a board fused as the README asks
        with connect(emu.port) as dev:
            assert dev.info.bod_mv == 4300


def test_resonator_error_is_invisible_to_the_mcu(firmware_built):
    with board(firmware_built, clock_ppm=-5000) as emu:  # 0.5 % slow, the Uno's ceramic resonator limit
        with connect(emu.port) as dev:
            result = dev.fire(300, arm=True)
        edges = emu.wait_edges(4)
    hold_on = next(e for e in edges if e.channel == "HOLD" and e.value == 1)
    couple_off = next(e for e in edges if e.channel == "COUPLE" and e.value == 0)
    assert result.applied_us == pytest.approx(300_000, abs=EDGE_LATENCY_US)  # what the MCU reports
    # now_us() (g_ticks + TCNT1, with a compare pending) agrees with the pins' own timing on the MCU clock
    assert result.applied_us == pytest.approx(couple_off.sim_us - hold_on.sim_us, abs=8)
    assert (couple_off.true_us - hold_on.true_us) == pytest.approx(300_000 / 0.995, abs=10)  # 1.5 ms longer


def test_status_polled_at_100_hz_causes_no_reset_and_every_fire_reports(firmware_built):
    """STATUS sent every 10 ms of the board's time without waiting for the replies (each ~20 ms
    long at 115200 baud): the device falls behind and drops input, but never stops feeding its
    watchdog. Paced on the simulated clock, so a loaded host changes nothing."""
    serial = pytest.importorskip("serial")
    with board(firmware_built) as emu:
        ser = serial.Serial(emu.port, 115200, timeout=0.05)
        got = bytearray()
        stop = threading.Event()

        def reader():
            while not stop.is_set():
                got.extend(ser.read(4096))

        t = threading.Thread(target=reader)
        t.start()

        def poll(sim_ms):
            end = emu.clock()[0] + sim_ms * 1000
            while emu.clock()[0] < end:
                ser.write(frame("STATUS"))
                emu.wait_sim(10)

        def quiet():
            """Let the device answer everything: its 64-byte input holds a few commands of ~20 ms each."""
            emu.wait_sim(300)

        try:
            ser.write(frame("SET DURATION_MS 200"))
            for _ in range(3):
                poll(400)
                # the commands go out on a quiet line (a newline first ends whatever partial
                # line the dropped input left), the flood goes on around them
                quiet()
                ser.write(b"\n" + frame("ARM"))
                emu.wait_sim(150)
                ser.write(b"\n" + frame("FIRE"))
                poll(100)
            poll(600)
            quiet()
        finally:
            stop.set()
            t.join()
            ser.close()
    items = []
    for raw in bytes(got).split(b"\n"):
        try:
            items.append(parse_line(raw))
        except SawbenchError:
            pass
    boots = [i for i in items if isinstance(i, Event) and i.name == "BOOT"]
    accepted = [i for i in items
                if not isinstance(i, Event) and i.fields.get("state") == "FIRING" and "seq" in i.fields]
    fired = [i for i in items if isinstance(i, Event) and i.name == "FIRED"]
    statuses = [i for i in items if not isinstance(i, Event) and "uptime_ms" in i.fields]
    assert boots == []  # no watchdog reset
    # A command can still drown in the host's own flood (the device's 64-byte receive buffer
    # drops what does not fit); every FIRE the device accepted must report.
    assert len(accepted) >= 2
    assert sorted(int(f.fields["seq"]) for f in fired) == sorted(int(a.fields["seq"]) for a in accepted)
    assert all(f.fields["abort"] == "NONE" and f.fields["ticks"] == "200" for f in fired)
    uptimes = [int(s.fields["uptime_ms"]) for s in statuses]
    assert len(statuses) > 50 and uptimes == sorted(uptimes)  # kept answering, never restarted


def test_tick_interrupt_latency_with_load_cell_and_status_polling(firmware_built):
    """Timer1 compare to its vector, under simavr: the HX711 clock pulses and the serial
    handling mask interrupts only briefly (docs: README "Timing")."""
    with board(firmware_built, hx711=True) as emu:
        emu.load(98.1)
        with connect(emu.port) as dev:
            emu.latency()  # drop the boot, where the first compare waits for sei()
            end = emu.clock()[0] + 2_000_000
            while emu.clock()[0] < end:  # STATUS at about 40 Hz of the board's time, as in the review
                dev.status()
                emu.wait_sim(25)
            lat = emu.latency()
    assert lat["n"] > 500  # ticks measured
    assert lat["p999_us"] <= 12.0, lat  # was 23 µs with digitalRead/digitalWrite HX711 clocking
    assert lat["max_us"] <= 30.0, lat


@pytest.mark.parametrize("active_low", [False, True])
def test_pin_layer_drives_the_channels_only_when_told(firmware_built, active_low):
    """The .ino's pin layer under simavr: the rest level is written before the pins become
    outputs (no energised glitch at boot, after a watchdog reset or in either polarity),
    and a fire energises HOLD for exactly the pull."""
    with board(firmware_built, active_low=active_low) as emu:
        emu.wait_sim(50)
        assert emu.edges() == []  # booted without energising anything
        with connect(emu.port) as dev:
            result = dev.fire(200, arm=True)
            dev.command("SELFTEST WDT")
            dev.wait_event("BOOT", LIVENESS_S)
            emu.wait_sim(100)
        edges = emu.wait_edges(4)
    assert [(e.channel, e.value) for e in edges] == [("COUPLE", 1), ("HOLD", 1), ("HOLD", 0), ("COUPLE", 0)], edges
    assert edges[2].sim_us - edges[1].sim_us == pytest.approx(200_000, abs=EDGE_LATENCY_US)
    assert result.applied_us == pytest.approx(edges[2].sim_us - edges[1].sim_us, abs=8)


def test_corrupt_fire_record_is_read_again_and_the_pull_is_kept(firmware_built):
    with board(firmware_built) as emu:
        with connect(emu.port) as dev:
            emu.corrupt_next_line("!F")  # the !FIRED line of this fire arrives with a bad checksum
            result = dev.fire(300, arm=True)
            assert dev.corrupt_lines == 1
            assert result.seq == 1 and result.ticks == 300 and result.boot == dev.boot
            assert dev.status().fires == 1  # fired once, not again


@pytest.mark.slow
def test_a_live_load_cell_fires_through_dtr_and_watchdog_resets(firmware_built):
    """The HX711 is a chip of its own: it keeps converting through every MCU reset, and the
    calibration comes back from EEPROM, so the pull after each reset is measured."""
    with board(firmware_built, hx711=True, dtr_reset_ms=300, bootloader="stock") as emu:
        emu.load(98.1)
        with connect(emu.port) as dev:
            dev.set_load_cell_calibration(1000)
            first = dev.fire(300, arm=True)
        peaks = [first.peak_force_n]
        for _ in range(2):  # each connection resets the board (DTR)
            with connect(emu.port) as dev:
                assert dev.info.calibrated and dev.info.counts_per_newton == 1000
                emu.wait_sim(100)
                assert dev.status().load_cell
                result = dev.fire(300, arm=True)
                assert result.measured, result.not_measured_reason
                peaks.append(result.peak_force_n)
                dev.command("SELFTEST WDT")  # and a watchdog reset under the same connection
                dev.wait_event("BOOT", LIVENESS_S)
                emu.wait_sim(100)
                result = dev.fire(300, arm=True)
                assert result.measured and result.seq == 1  # a new boot counts from 1
                peaks.append(result.peak_force_n)
        assert emu.reset_causes == ["DTR", "DTR", "DTR"]  # the watchdog resets happened inside the MCU
    assert peaks == pytest.approx([98.1] * 5, abs=0.05)


def test_a_reset_in_the_middle_of_a_load_cell_read_does_not_silence_the_cell(firmware_built):
    """A port opened at a random instant resets the board wherever the firmware is, also
    halfway through clocking a word out of the HX711. The chip rewrites its output at every
    conversion, so the cell is live again after the reboot (the emulator once kept the
    abandoned word, DOUT high, for ever: a load cell lost to one unlucky DTR edge)."""
    with board(firmware_built, hx711=True) as emu:
        with connect(emu.port) as dev:
            emu.wait_sim(100)
            assert dev.status().load_cell
            # at rest the word is 12345 = 0x003039: its 11th bit from the top is a 1, so the
            # abandoned read leaves DOUT high, the chip's "not ready"
            emu.reset_during_load_cell_read(11)
            dev.wait_event("BOOT", LIVENESS_S)
            assert emu.reset_causes == ["EXTERNAL"]
            emu.wait_sim(100)
            st = dev.status()
            assert st.load_cell and st.load_cell_samples >= 4, st  # 80 conversions a second
