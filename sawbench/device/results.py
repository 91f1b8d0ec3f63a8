"""Parsed results of the impulse applicator: device info, status, one fire.

What the device *commands* and what it *measures* are kept apart (docs/device.md,
"What a fire record means"):

* ``requested_ms`` is the commanded duration and ``edge_interval_ms`` is the MCU
  timing its own output edges on the resonator that also set the duration. Neither
  shows that a pull reached the robot.
* A measured duration and force come only from the load cell in the rope, and only
  when it was live through the whole pull, calibrated (EEPROM record with a good
  CRC) and tared before this fire, and when the output read-back confirmed both
  magnets switched. Otherwise the load-cell fields are ``None`` and
  ``not_measured_reason`` says why.
"""
from __future__ import annotations

from dataclasses import dataclass

from sawbench.device.errors import ProtocolError


def _int(fields: dict[str, str], key: str) -> int:
    try:
        return int(fields[key])
    except (KeyError, ValueError):
        raise ProtocolError(f"device line lacks integer field {key!r}: {fields}") from None


def _opt_int(fields: dict[str, str], key: str, default: int = 0) -> int:
    return _int(fields, key) if key in fields else default


def _flag(fields: dict[str, str], key: str) -> bool:
    return fields.get(key) == "1"


@dataclass(frozen=True)
class DeviceInfo:
    """Answer to HELLO."""

    protocol: int
    firmware: str
    device: str
    min_duration_ms: int
    max_duration_ms: int
    tick_us: int
    reset_cause: str
    load_cell: bool
    calibrated: bool = False
    bod_mv: int = 0
    boot: str = ""
    counts_per_newton: int | None = None  # the stored calibration (None: not calibrated)

    @classmethod
    def from_fields(cls, f: dict[str, str]) -> "DeviceInfo":
        cal = _flag(f, "cal")
        return cls(_int(f, "proto"), f.get("fw", "?"), f.get("dev", "?"), _int(f, "min_ms"), _int(f, "max_ms"),
                   _int(f, "tick_us"), f.get("reset", "UNKNOWN"), _flag(f, "lc"), cal,
                   _opt_int(f, "bod_mv"), f.get("boot", ""), _opt_int(f, "lc_cal") if cal and "lc_cal" in f else None)


@dataclass(frozen=True)
class Status:
    """Answer to STATUS."""

    state: str
    duration_ms: int
    key_on: bool
    estop: bool
    hold: bool
    couple: bool
    fault: str
    fires: int
    uptime_ms: int
    reset_cause: str
    load_cell: bool
    force_n: float | None
    calibrated: bool = False
    tared: bool = False
    taring: bool = False
    hold_drain_high: bool = False
    couple_drain_high: bool = False
    bod_mv: int = 0
    boot: str = ""
    interlock: bool = False         # powered up with the key ON: ARM waits for a key OFF -> ON
    load_cell_counts: int | None = None  # last reading, tare removed, in counts (None: no live cell)
    load_cell_samples: int = 0      # readings since boot (wraps at 65536)

    @classmethod
    def from_fields(cls, f: dict[str, str]) -> "Status":
        lc = _flag(f, "lc")
        return cls(f.get("state", "?"), _int(f, "dur_ms"), _flag(f, "key"), _flag(f, "estop"),
                   _flag(f, "hold"), _flag(f, "couple"), f.get("fault", "?"), _int(f, "fires"),
                   _int(f, "uptime_ms"), f.get("reset", "UNKNOWN"), lc, _int(f, "force_cn") / 100.0 if lc else None,
                   _flag(f, "cal"), _flag(f, "tare"), _flag(f, "taring"), _flag(f, "hold_fb"), _flag(f, "couple_fb"),
                   _opt_int(f, "bod_mv"), f.get("boot", ""), _flag(f, "interlock"),
                   _opt_int(f, "lc_raw") if lc else None, _opt_int(f, "lc_n"))


@dataclass(frozen=True)
class FireResult:
    """What one fire did, from the device's ``!FIRED`` event (or the ``LAST`` reply).

    ``requested_ms``: commanded duration. ``edge_interval_ms``: the MCU's timer between
    its two output edges (HOLD on, COUPLE off), 4 µs resolution, on the same resonator
    as the duration (±0.5 % on an Uno). ``release_ms``/``decouple_ms``: device uptime
    of those edges. ``readback_ok``: both MOSFET drains followed their gates (on
    during the pull, off after it).

    Load-cell values (``None`` unless :attr:`measured`): ``load_onset_ms`` and
    ``load_end_ms`` (first and last sample at or above the threshold, ms after
    release), ``measured_duration_ms`` (end − onset + one sample period, see
    docs/device.md), ``peak_force_n``, ``mean_force_n`` (samples above the
    threshold), ``impulse_ns`` (∫F dt over the window). ``not_measured_reason``
    says why they are missing.
    """

    seq: int
    requested_ms: int
    edge_interval_ms: float
    ticks: int
    applied_us: int
    release_ms: int
    decouple_ms: int
    abort: str | None
    readback_ok: bool
    load_cell_live: bool
    calibrated: bool
    tared: bool
    peak_force_n: float | None
    mean_force_n: float | None
    load_onset_ms: int | None
    load_end_ms: int | None
    measured_duration_ms: float | None
    impulse_ns: float | None
    samples: int
    not_measured_reason: str | None
    boot: str = ""

    @property
    def aborted(self) -> bool:
        return self.abort is not None

    @property
    def measured(self) -> bool:
        """Load-cell values are present (a pull that reached the rope, measured)."""
        return self.not_measured_reason is None

    @classmethod
    def from_fields(cls, f: dict[str, str]) -> "FireResult":
        """Parse and check one fire record; inconsistent records raise :class:`ProtocolError`."""
        abort = f.get("abort", "NONE")
        requested, ticks = _int(f, "dur_ms"), _int(f, "ticks")
        if abort == "NONE" and ticks != requested:
            raise ProtocolError(f"device reports a complete fire #{f.get('seq')} of {ticks} ticks for {requested} ms: "
                                "the record is inconsistent and is not used")
        rb, lc, cal, tare = _flag(f, "rb"), _flag(f, "lc"), _flag(f, "cal"), _flag(f, "tare")
        n = _int(f, "n")
        onset, end = _int(f, "onset_ms"), _int(f, "end_ms")
        peak_cn, mean_cn = _int(f, "peak_cn"), _opt_int(f, "mean_cn", -1)
        window_ms = (_int(f, "decouple_ms") - _int(f, "release_ms"))
        reason = None
        if abort != "NONE":
            reason = f"the pull was aborted ({abort})"
        elif not rb:
            reason = "the output read-back did not confirm the magnets switched (coil supply cut or a MOSFET open)"
        elif not lc:
            reason = "no live load cell through the pull"
        elif not cal:
            reason = "the load cell is not calibrated (SET LC_CAL)"
        elif not tare:
            reason = "the load cell was not tared before this fire"
        elif onset < 0 or end < 0:
            reason = "the load cell saw no force above the threshold: the rope did not pull"
        measured = reason is None
        period_ms = None
        if measured and n > 1:
            # mean sample period over the window (release .. end of the RELEASED dwell)
            period_ms = max(1.0, (window_ms + 500) / n)
        return cls(
            seq=_int(f, "seq"), requested_ms=requested, edge_interval_ms=_int(f, "applied_us") / 1000.0,
            ticks=ticks, applied_us=_int(f, "applied_us"), release_ms=_int(f, "release_ms"),
            decouple_ms=_int(f, "decouple_ms"), abort=None if abort == "NONE" else abort,
            readback_ok=rb, load_cell_live=lc, calibrated=cal, tared=tare,
            peak_force_n=peak_cn / 100.0 if measured else None,
            mean_force_n=mean_cn / 100.0 if measured and mean_cn >= 0 else None,
            load_onset_ms=onset if measured else None, load_end_ms=end if measured else None,
            measured_duration_ms=(end - onset + period_ms) if measured and period_ms else None,
            impulse_ns=_int(f, "impulse_mns") / 1000.0 if measured else None,
            samples=n, not_measured_reason=reason, boot=f.get("boot", ""),
        )

    def record_fields(self) -> dict[str, float | str]:
        """Fields for a push record (``PushRecord``): commanded and MCU values always,
        load-cell values only when measured, otherwise ``not_measured_reason``."""
        out: dict[str, float | str] = {"commanded_duration_ms": float(self.requested_ms),
                                       "mcu_edge_interval_ms": self.edge_interval_ms}
        if self.measured:
            for key, value in (("measured_duration_ms", self.measured_duration_ms),
                               ("measured_force_n", self.peak_force_n), ("mean_force_n", self.mean_force_n),
                               ("load_onset_ms", self.load_onset_ms), ("load_end_ms", self.load_end_ms),
                               ("measured_impulse_ns", self.impulse_ns)):
                if value is not None:
                    out[key] = float(value)
        else:
            out["not_measured_reason"] = str(self.not_measured_reason)
        return out

    def summary(self) -> str:
        """One line for people: commanded, MCU and load-cell values kept apart."""
        head = (f"fire #{self.seq}: requested {self.requested_ms} ms, MCU edge interval {self.edge_interval_ms:.3f} ms "
                f"({self.ticks} ticks), released at {self.release_ms} ms, decoupled at {self.decouple_ms} ms")
        if self.measured:
            return (head + f"; load cell: {self.measured_duration_ms:.1f} ms, peak {self.peak_force_n:.2f} N, "
                    f"impulse {self.impulse_ns:.2f} N·s")
        return head + f"; not measured: {self.not_measured_reason}"
