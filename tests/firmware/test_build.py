"""Build the AVR firmware, run the core's host tests, check the size report."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from sawbench.device import emulator

FW = Path(__file__).resolve().parents[2] / "firmware" / "impulse_applicator"


def make(*targets: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["make", "-C", str(FW), *targets], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def avr_toolchain():
    why = emulator.toolchain_missing()
    if why:
        pytest.skip(f"AVR toolchain not installed: {why}")


@pytest.mark.slow
def test_host_tests_pass():
    if shutil.which("g++") is None or shutil.which("make") is None:
        pytest.skip("g++/make not installed")
    proc = make("test")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = re.search(r"host tests: (\d+) tests, (\d+) checks, 0 failed checks, 0 failed tests", proc.stdout)
    assert summary, proc.stdout[-2000:]
    assert int(summary.group(1)) >= 30
    for name in ("estop_wins_in_every_state", "fire_duration_exact_in_ticks", "guard_hold_max_faults",
                 "fire_without_arm_is_refused", "durations_outside_limits_are_refused", "random_walk_keeps_invariants",
                 "readback_flags_a_pull_whose_coil_supply_was_cut", "pending_record_is_never_overwritten",
                 "guard_catches_an_output_on_in_the_wrong_state", "load_cell_dropout_is_not_live",
                 "calibration_is_stored_with_a_crc", "output_never_blocks_and_input_waits_for_it",
                 "state_changing_commands_need_the_checksum", "estop_latches_until_released_and_key_cycled"):
        assert f"PASS {name}" in proc.stdout


def test_avr_build_prints_sizes(avr_toolchain):
    proc = make("all")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (FW / "build/avr/impulse_applicator.elf").exists()
    hexfile = FW / "build/avr/impulse_applicator.hex"
    text = hexfile.read_text()
    assert text.startswith(":")
    # flash only: the fuses the ELF declares are not in the .hex (avrdude would refuse addresses past 32 KB)
    assert ":02000004" not in text and ":02000002" not in text
    flash = re.search(r"Program:\s+(\d+) bytes", proc.stdout)
    ram = re.search(r"Data:\s+(\d+) bytes", proc.stdout)
    assert flash and ram, proc.stdout
    assert "atmega328p" in proc.stdout
    assert 2000 < int(flash.group(1)) < 30 * 1024  # leaves room for the 2 KB bootloader
    assert int(ram.group(1)) < 1024  # at least half the 2 KB SRAM stays free for the stack


def test_simavr_bridge_builds(avr_toolchain):
    proc = make("simavr-bridge")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (FW / "build/simavr_bridge").exists()


def test_build_dir_is_ignored():
    assert "build/" in (FW / ".gitignore").read_text()
