"""Parsed results of the impulse applicator: device info, status, one fire."""
from __future__ import annotations

from dataclasses import dataclass

from sawbench.device.errors import ProtocolError


def _int(fields: dict[str, str], key: str) -> int:
    try:
        return int(fields[key])
    except (KeyError, ValueError):
        raise ProtocolError(f"device line lacks integer field {key!r}: {fields}") from None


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

    @classmethod
    def from_fields(cls, f: dict[str, str]) -> "DeviceInfo":
        return cls(_int(f, "proto"), f.get("fw", "?"), f.get("dev", "?"), _int(f, "min_ms"), _int(f, "max_ms"),
                   _int(f, "tick_us"), f.get("reset", "UNKNOWN"), f.get("lc") == "1")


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

    @classmethod
    def from_fields(cls, f: dict[str, str]) -> "Status":
        lc = f.get("lc") == "1"
        return cls(f.get("state", "?"), _int(f, "dur_ms"), f.get("key") == "1", f.get("estop") == "1",
                   f.get("hold") == "1", f.get("couple") == "1", f.get("fault", "?"), _int(f, "fires"),
                   _int(f, "uptime_ms"), f.get("reset", "UNKNOWN"), lc, _int(f, "force_cn") / 100.0 if lc else None)


@dataclass(frozen=True)
class FireResult:
    """What one fire really did, from the device's ``!FIRED`` event.

    ``duration_ms_measured`` is the time between the two output edges (HOLD released the
    weight, COUPLE let go of the rope), measured with the firmware's hardware timer.
    ``release_ms`` and ``decouple_ms`` are device-uptime timestamps of those edges.
    Force fields come from the optional load cell and are ``None`` without one.
    """

    seq: int
    requested_ms: int
    duration_ms_measured: float
    ticks: int
    applied_us: int
    release_ms: int
    decouple_ms: int
    abort: str | None
    peak_force_n: float | None
    force_onset_ms: int | None
    force_end_ms: int | None
    impulse_ns: float | None
    samples: int

    @property
    def aborted(self) -> bool:
        return self.abort is not None

    @classmethod
    def from_fields(cls, f: dict[str, str]) -> "FireResult":
        lc = f.get("lc") == "1"
        applied = _int(f, "applied_us")
        abort = f.get("abort", "NONE")

        def opt(key: str) -> int | None:
            value = _int(f, key)
            return value if lc and value >= 0 else None

        peak = opt("peak_cn")
        impulse = _int(f, "impulse_mns") if lc else None
        return cls(
            seq=_int(f, "seq"), requested_ms=_int(f, "dur_ms"), duration_ms_measured=applied / 1000.0,
            ticks=_int(f, "ticks"), applied_us=applied, release_ms=_int(f, "release_ms"),
            decouple_ms=_int(f, "decouple_ms"), abort=None if abort == "NONE" else abort,
            peak_force_n=None if peak is None else peak / 100.0, force_onset_ms=opt("onset_ms"),
            force_end_ms=opt("end_ms"), impulse_ns=None if impulse is None else impulse / 1000.0,
            samples=_int(f, "n"),
        )

    def record_fields(self) -> dict[str, float]:
        """Fields for a trial record: ``measured_duration_ms`` and, with a load cell, ``measured_force_n``."""
        out = {"measured_duration_ms": self.duration_ms_measured}
        if self.peak_force_n is not None:
            out["measured_force_n"] = self.peak_force_n
        return out
