"""Fixtures: the real impulse-applicator firmware running under simavr on a pty.

``emulated_device`` yields the pty path of a freshly booted board with the arm key
ON (reusable by any test that needs a device); ``emulator`` yields the
:class:`~sawbench.device.emulator.EmulatedApplicator` itself for tests that also
drive the inputs or inject faults. Both skip with the reason when the AVR toolchain
or simavr is not installed.
"""
from __future__ import annotations

import pytest

from sawbench.device import emulator as emu_mod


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
