"""Calibrating the applicator's load cell with a known mass (``sawbench device calibrate``).

The HX711 reports counts; the firmware turns them into newtons with ``LC_CAL`` (counts
per newton), kept in its EEPROM with a CRC. With the rope slack the load cell is tared;
then a known mass m hangs on it, and

    counts per newton = (mean reading − tare) / (m · g),   g = 9.80665 m/s² (standard gravity),

averaged over distinct readings (the HX711 gives 80 per second). The result is stored on
the device and checked: the force it then reports must be m · g within one count's worth.
"""
from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass
from typing import Callable

from sawbench.device.client import ImpulseApplicator
from sawbench.device.errors import DeviceError
from sawbench.device.results import Status

STANDARD_GRAVITY = 9.80665
READ_TIMEOUT_S = 5.0
#: Below this many counts a hung mass is indistinguishable from a slack rope.
MIN_COUNTS = 50


@dataclass(frozen=True)
class Calibration:
    """The outcome of one calibration."""

    known_mass_kg: float
    expected_n: float            # m · g
    counts: float                # mean reading with the mass hung, tare removed
    counts_spread: float         # standard deviation of those readings
    samples: int
    counts_per_newton: int       # what was stored on the device
    force_n: float               # what the device reports afterwards

    @property
    def error_n(self) -> float:
        return self.force_n - self.expected_n


def read_load_cell(dev: ImpulseApplicator, samples: int, timeout_s: float = READ_TIMEOUT_S) -> list[Status]:
    """STATUS at ``samples`` distinct load-cell readings, each a new HX711 conversion."""
    out: list[Status] = []
    last = None
    deadline = time.monotonic() + timeout_s
    while len(out) < samples:
        st = dev.status()
        if not st.load_cell or st.load_cell_counts is None:
            raise DeviceError("no live load cell: check the HX711's wiring (docs: firmware README, Load cell)")
        if st.load_cell_samples != last:
            last = st.load_cell_samples
            out.append(st)
            deadline = time.monotonic() + timeout_s
        elif time.monotonic() > deadline:
            raise DeviceError("the load cell stopped giving new readings")
        else:
            time.sleep(0.005)
    return out


def calibrate(dev: ImpulseApplicator, known_mass_kg: float, confirm: Callable[[str], None], *,
              samples: int = 16) -> Calibration:
    """Tare, hang ``known_mass_kg``, compute and store the calibration, check it.

    ``confirm(message)`` returns when the operator has done what ``message`` asks (the
    command line waits for Enter).
    """
    if not (math.isfinite(known_mass_kg) and known_mass_kg > 0):
        raise DeviceError(f"--known-mass: expected a mass in kg above 0, got {known_mass_kg!r}")
    expected = known_mass_kg * STANDARD_GRAVITY
    confirm("Take every load off the load cell (the rope slack, nothing hanging), then press Enter")
    dev.tare()
    confirm(f"Hang the {known_mass_kg:g} kg mass from the load cell, let it settle, then press Enter")
    readings = [st.load_cell_counts for st in read_load_cell(dev, samples)]
    counts = statistics.fmean(readings)
    if abs(counts) < MIN_COUNTS:
        raise DeviceError(f"the load cell reads {counts:.0f} counts with the mass hung, no more than with the rope "
                          "slack: is the mass on the load cell? Nothing was stored")
    per_newton = round(counts / expected)
    if per_newton == 0:
        raise DeviceError(f"{counts:.0f} counts for {expected:.2f} N is less than one count per newton: the load "
                          "cell is too coarse for this mass; use a heavier one. Nothing was stored")
    dev.set_load_cell_calibration(per_newton)
    forces = [st.force_n for st in read_load_cell(dev, samples)]  # as the device now reports it
    return Calibration(known_mass_kg=known_mass_kg, expected_n=expected, counts=counts,
                       counts_spread=statistics.pstdev(readings), samples=len(readings),
                       counts_per_newton=per_newton, force_n=statistics.fmean(forces))
