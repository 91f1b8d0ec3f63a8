"""The real ELF under simavr: an ESTOP or FAULT latch survives every kind of reset (DTR, watchdog,
reset pin, brown-out, power-up) until the key is turned OFF and ON, and a power-up with the key
ON refuses ARM until a key cycle. The board is a stock Uno: every open of its port resets it and
its bootloader (Optiboot 4.4) passes no reset cause, so the firmware has only its RAM and EEPROM
to go by."""
from __future__ import annotations

import pytest

from sawbench.device import CommandRefused

from .conftest import board, connect

RESETS = ["DTR", "WATCHDOG", "EXTERNAL", "BROWNOUT", "POWER"]
UNO = dict(dtr_reset_ms=300, bootloader="stock", speed=0)


def refused(dev, code):
    with pytest.raises(CommandRefused) as info:
        dev.arm()
    assert info.value.code == code, info.value


def key_cycle(emu):
    emu.key(False)
    emu.wait_sim(40)
    emu.key(True)
    emu.wait_sim(40)


def long_press_arms_nothing(emu, dev, latched):
    edges = len(emu.edges())
    emu.button(True)
    emu.wait_sim(2500)  # longer than the 2 s long press that arms from the panel
    emu.button(False)
    emu.wait_sim(40)
    assert dev.status().state == latched
    assert len(emu.edges()) == edges  # nothing energised


def make_latch(emu, dev, what):
    if what == "FAULT":
        emu.mosfet("COUPLE", False)  # an open MOSFET: the read-back faults at ARM
        dev.arm()
        emu.wait_sim(30)
        emu.mosfet("COUPLE", True)
    else:
        dev.arm()
        emu.estop(True)
        emu.wait_sim(20)
        if what == "ESTOP released":
            emu.estop(False)
            emu.wait_sim(200)
    return "FAULT" if what == "FAULT" else "ESTOP"


@pytest.mark.parametrize("what", ["ESTOP held", "ESTOP released", "FAULT"])
@pytest.mark.slow
def test_a_latch_survives_every_reset_until_the_key_is_cycled(firmware_built, what):
    with board(firmware_built, **UNO) as emu:
        dev = connect(emu.port)
        latched = make_latch(emu, dev, what)
        st = dev.status()
        assert st.state == latched and not st.couple
        fault = st.fault
        code = 423 if latched == "ESTOP" else 409
        causes = []
        try:
            for cause in RESETS:
                if cause == "DTR":
                    dev.close()
                    dev = connect(emu.port)  # opening the port resets the board
                else:
                    emu.reset(cause)
                    emu.wait_sim(50)
                st = dev.status()
                causes.append(st.reset_cause)
                assert st.state == latched, f"{what} lost by a {cause} reset"
                assert st.fault == fault and st.key_on and not st.couple and not st.hold
                refused(dev, code)
                if cause == "POWER":
                    long_press_arms_nothing(emu, dev, latched)
        finally:
            dev.close()
        assert emu.reset_causes == ["DTR", "DTR", "WATCHDOG", "EXTERNAL", "BROWNOUT", "POWER"]
        # what the firmware can tell behind Optiboot 4.4: nothing, but RAM lost means power
        assert causes == ["UNKNOWN"] * 4 + ["POWER"]
        with connect(emu.port) as dev:
            emu.estop(False)
            emu.wait_sim(200)
            refused(dev, code)  # released is not enough: the key must be turned OFF and ON
            key_cycle(emu)
            assert dev.status().state == "SAFE"
            result = dev.fire(200, arm=True)
            assert result.abort is None and result.ticks == 200
        with connect(emu.port) as dev:  # cleared for good, also in EEPROM
            emu.reset("POWER")
            emu.wait_sim(50)
            dev.link.drain()
            assert dev.status().state == "SAFE"


def test_power_up_with_the_key_on_refuses_arm_until_a_key_cycle(firmware_built):
    with board(firmware_built, **UNO) as emu:
        with connect(emu.port) as dev:
            dev.fire(200, arm=True)  # a warm reset (the port opened) with the key ON needs no cycle
            emu.reset("POWER")  # the supply comes back with the key still ON
            emu.wait_sim(50)
            st = dev.status()
            assert st.reset_cause == "POWER" and st.interlock and st.state == "SAFE"
            refused(dev, 430)
            long_press_arms_nothing(emu, dev, "SAFE")
            refused(dev, 430)
        with connect(emu.port) as dev:  # neither a DTR reset ...
            refused(dev, 430)
            emu.reset("WATCHDOG")  # ... nor a watchdog reset clears it
            emu.wait_sim(50)
            refused(dev, 430)
            key_cycle(emu)
            assert not dev.status().interlock
            result = dev.fire(200, arm=True)
            assert result.ticks == 200


def test_brownout_with_the_key_on_needs_a_key_cycle_when_the_cause_is_known(firmware_built):
    with board(firmware_built, bootloader="r2") as emu:  # Optiboot 8 passes the reset flags
        with connect(emu.port) as dev:
            emu.reset("BROWNOUT")
            emu.wait_sim(50)
            st = dev.status()
            assert st.reset_cause == "BROWNOUT" and st.interlock
            refused(dev, 430)
