"""Errors of the impulse-applicator client; all are :class:`DeviceError`."""
from __future__ import annotations

from typing import Any

from sawbench.errors import SawbenchError


class DeviceError(SawbenchError):
    """Any failure talking to the impulse applicator. Never leaves a call hanging."""


class DeviceTimeout(DeviceError):
    """The device did not answer within the timeout."""


class DeviceDisconnected(DeviceError):
    """The serial port is missing, vanished (unplugged) or failed with an OS error."""


class ProtocolError(DeviceError):
    """A line from the device was garbled, had a bad checksum or an unsupported version."""


_HINTS = {
    424: "turn the arm key switch ON",
    423: "release the emergency stop, then turn the arm key OFF and ON again",
    425: "arm first (ARM, with the key switch ON)",
    409: "wait for the current fire to finish, or DISARM; a FAULT is left by turning the key OFF and ON",
    426: "no live HX711 load cell (not connected, or it stopped answering)",
    427: "the output read-back failed: check the coil supply, the MOSFETs and the A0/A1 dividers",
    428: "the brown-out fuse is below 4.3 V: set the extended fuse (firmware README, Fuses)",
    429: "the previous fire record is not reported yet; read it first",
    402: "state-changing commands need the *XXXX checksum",
    430: "the board powered up with the arm key ON: turn the key OFF and ON again before arming",
}
# 422 names the setting it refused and its range (protocol 3).
_RANGE_HINTS = {
    "DURATION_MS": "choose a duration from {min} to {max} ms",
    "LC_CAL": "the calibration is counts per newton, non-zero, from {min} to {max} (negative for a cell "
              "wired the other way round)",
    "LC_THRESH_CN": "the threshold is in centinewton, from {min} to {max}",
}


def refusal_hint(code: int, fields: dict[str, str]) -> str | None:
    """What to do about a refusal, in words; None if there is nothing to say."""
    if code == 422:
        hint = _RANGE_HINTS.get(fields.get("key", ""))
        return hint.format(min=fields.get("min", "?"), max=fields.get("max", "?")) if hint else None
    return _HINTS.get(code)


class CommandRefused(DeviceError):
    """The device answered with a non-200 status code."""

    def __init__(self, command: str, code: int, reason: str, fields: dict[str, str]):
        self.command, self.code, self.reason, self.fields = command, code, reason, dict(fields)
        extra = " ".join(f"{k}={v}" for k, v in fields.items() if k != "tag")
        hint = refusal_hint(code, fields)
        msg = f"device refused {command!r}: {code} {reason}" + (f" ({extra})" if extra else "")
        super().__init__(msg + (f"; {hint}" if hint else ""))


class FireAborted(DeviceError):
    """A fire started but was cut short (e-stop, key off, DISARM, guard); ``result`` has the timing."""

    def __init__(self, result: Any):
        self.result = result
        super().__init__(
            f"fire #{result.seq} aborted by {result.abort} after {result.edge_interval_ms:.3f} ms "
            f"(MCU edge interval) of {result.requested_ms} ms"
        )


class PullNotRecorded(DeviceError):
    """The device fired (or may have fired) but no valid record of the pull could be read.

    ``pull`` keeps what is known, so the pull is stored rather than lost: ``seq``, ``boot``,
    ``requested_ms``, ``fired_at`` (UTC, ISO 8601), ``fields`` (the device's record as
    received, or None) and ``why``.
    """

    def __init__(self, message: str, pull: dict[str, Any]):
        self.pull = dict(pull, why=message)
        super().__init__(message)
