"""Fixtures: the real impulse-applicator firmware running under simavr on a pty.

``emulated_device`` yields the pty path of a freshly booted board with the arm key
ON (reusable by any test that needs a device); ``emulator`` yields the
:class:`~sawbench.device.emulator.EmulatedApplicator` itself for tests that also
drive the inputs or inject faults. Both skip with the reason when the AVR toolchain
or simavr is not installed.

Waiting on the board is synchronised on what it does (its simulated clock, its events and
output edges), never on wall-clock deadlines: on a loaded host the simulation runs slower
than real time but never wrongly. The wall-clock limits left (``LIVENESS_S``) only catch a
board that stopped, so the tests pass at any load.
"""
from __future__ import annotations

import threading
import time
from contextlib import contextmanager

import pytest

from sawbench.device import ImpulseApplicator
from sawbench.device import emulator as emu_mod

#: Only a hung board or bridge takes this long; never a synchronisation.
LIVENESS_S = 60.0

#: How late a channel edge may be against its 1 ms tick (µs). The edges are switched in the
#: tick interrupt, which waits for the longest interrupts-off section of ``loop()`` (a
#: command's state change, the load cell's bookkeeping: about 15 µs at 16 MHz) and one
#: serial interrupt; ``now_us()`` reads the time at 4 µs resolution. So an edge interval
#: (``applied_us``) may differ from its ticks x 1000 by this much, never by a tick.
EDGE_LATENCY_US = 32


def connect(port: str, **kw) -> ImpulseApplicator:
    """The client with liveness timeouts: every wait ends on the board's answer."""
    kw.setdefault("timeout", LIVENESS_S / 4)
    kw.setdefault("handshake_timeout", LIVENESS_S)
    return ImpulseApplicator.open(port, **kw)


def after_release(emu, ms, action):
    """A thread that runs ``action`` ``ms`` of simulated time after HOLD released the weight."""
    def run():
        deadline = time.monotonic() + LIVENESS_S
        while not any(e.channel == "HOLD" and e.value == 1 for e in emu.edges()) and time.monotonic() < deadline:
            time.sleep(0.005)
        emu.wait_sim(ms)
        action()
    t = threading.Thread(target=run)
    t.start()
    return t


@contextmanager
def board(firmware_built, **kw):
    """A fresh simulated board with the options of :class:`EmulatedApplicator`."""
    emu = emu_mod.EmulatedApplicator(build_first=False, **kw)
    emu.start()
    try:
        yield emu
    finally:
        emu.stop()


@pytest.fixture(scope="session")
def firmware_built() -> None:
    why = emu_mod.toolchain_missing()
    if why:
        pytest.skip(f"AVR toolchain/simavr not installed: {why}")
    emu_mod.build()


@pytest.fixture
def emulator(firmware_built):
    emu = emu_mod.EmulatedApplicator(build_first=False)
    emu.start()
    try:
        yield emu
    finally:
        emu.stop()


@pytest.fixture
def emulator_hx711(firmware_built):
    emu = emu_mod.EmulatedApplicator(build_first=False, hx711=True)
    emu.start()
    try:
        yield emu
    finally:
        emu.stop()


@pytest.fixture
def emulated_device(emulator) -> str:
    """Path of the pty of an emulated, booted applicator (key switch ON)."""
    return emulator.port
