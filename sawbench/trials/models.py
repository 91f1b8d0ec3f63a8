"""Trial records: one pydantic model per test, sharing a base.

A record is one version of a trial's outcome. Corrections add a new version with a
reason; the latest version is current. Values are range-checked so that unit slips
(radians for degrees, centimetres for metres) are refused with an explanation.

The outcome fields are declared with :func:`outcome`, which attaches what a person needs
to enter them (label, unit, hint, whether the interactive walk asks for them, which tests
need them). :mod:`sawbench.trials.fields` reads these declarations; every entry path,
the CSV template, the form, the export and the report take their fields from there, so
adding an outcome is one declaration here.
"""
from __future__ import annotations

import math
from datetime import datetime, timezone
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .trial import TestName

RECORD_SCHEMA_VERSION = 1
#: done: run and measured; not_run: skipped by the stop rule; aborted: started, not finished;
#: invalid: run, but the measurement cannot be used; pending: to be run again, an earlier
#: version withdrawn (the stop rule's not_run after the fall that caused it was corrected).
#: People enter the first four (``sawbench.trials.fields.STATUSES``); only the write path writes
#: ``pending``.
Status = Literal["done", "not_run", "aborted", "invalid", "pending"]
Source = Literal["hardware", "sim"]
#: Key of the outcome metadata inside a field's ``json_schema_extra``.
OUTCOME_KEY = "sawbench_outcome"


def outcome(*, label: str, unit: str | None = None, hint: str = "", ask: str | None = None,
            required_for: tuple[TestName, ...] = (), entered: bool = True, suspicious_above: float | None = None,
            tolerance: float | None = None, sheet: str | None = None, **constraints) -> Any:
    """Declare an outcome field of a record model (default None, i.e. not measured).

    ``label``/``unit``/``hint``: how forms, sheets and prompts name it. ``ask``: "required"
    or "optional" when the interactive walk asks for it (None: not asked; the value comes
    from a device, a log, the CSV or the form). ``required_for``: the tests whose *done*
    records must carry it. ``entered``: False for values derived by sawbench (from a log),
    which people do not type. ``suspicious_above``: values above it are likely unit slips.
    ``tolerance``: how far a typed value may differ from the value measured from a log for
    the same trial (beyond it the entry is refused, listing both; None: they must be equal).
    ``sheet``: the header of the field's writing box on the printed trial sheets (None: the
    sheet has no box for it; the box's width follows from the field's kind, and planning
    refuses a sheet that would no longer fit the paper, see ``sawbench.campaign.sheet_pages``).
    ``constraints`` (``ge``, ``le``) are hard limits.
    """
    meta = {"label": label, "unit": unit, "hint": hint, "ask": ask,
            "required_for": [TestName(t).value for t in required_for],
            "entered": entered, "suspicious_above": suspicious_above, "tolerance": tolerance, "sheet": sheet}
    return Field(None, json_schema_extra={OUTCOME_KEY: meta}, **constraints)


def utcnow() -> datetime:
    """Current time in UTC (timezone-aware)."""
    return datetime.now(timezone.utc)


class RecordBase(BaseModel):
    """Fields every record carries."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    schema_version: int = RECORD_SCHEMA_VERSION
    campaign_id: str
    trial_id: str
    test: str
    controller: str
    source: Source = "hardware"
    robot: Optional[str] = None
    recorded_at: datetime = Field(default_factory=utcnow)
    operator: Optional[str] = None
    notes: str = ""
    status: Status = "done"
    version: int = Field(1, ge=1)
    reason: Optional[str] = None
    protocol_hash: str
    sawbench_version: str = ""
    sim: Optional[dict[str, Any]] = None

    @field_validator("recorded_at")
    @classmethod
    def _utc(cls, v: datetime) -> datetime:
        if v.tzinfo is None:
            raise ValueError("recorded_at must carry a timezone (UTC)")
        return v.astimezone(timezone.utc)

    @model_validator(mode="after")
    def _reason(self):
        if self.version > 1 and not (self.reason and self.reason.strip()):
            raise ValueError("a correction (version > 1) needs a reason")
        return self

    @model_validator(mode="after")
    def _required_outcomes(self):
        if self.status == "done":
            missing = [name for name, info in type(self).model_fields.items()
                       if self.test in ((info.json_schema_extra or {}).get(OUTCOME_KEY) or {}).get("required_for", ())
                       and getattr(self, name) is None]
            if missing:
                raise ValueError(f"a done {self.test} trial needs {', '.join(missing)}")
        elif self.status == "pending":
            given = [name for name, info in type(self).model_fields.items()
                     if OUTCOME_KEY in (info.json_schema_extra or {}) and getattr(self, name) is not None]
            if given:
                raise ValueError(f"a pending record carries no outcome (got {', '.join(given)})")
        return self


def _finite(v, name):
    if v is not None and not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v}")
    return v


class PushRecord(RecordBase):
    """Outcome of a push trial: did the robot fall?"""

    test: Literal["push"] = TestName.PUSH.value
    fell: Optional[bool] = outcome(label="Did it fall?", hint="yes or no", ask="required", required_for=(TestName.PUSH,),
                                   sheet="Fell?")
    steps_taken: Optional[int] = outcome(label="Steps taken", hint="blank if not counted", ask="optional",
                                         sheet="Steps taken", ge=0, le=100)
    measured_force_n: Optional[float] = outcome(label="Measured peak force", unit="N",
                                                hint="from a load cell; blank if not measured", ge=0, le=5000)
    measured_duration_ms: Optional[float] = outcome(label="Measured pull duration", unit="ms",
                                                    hint="from a load cell in the rope (onset to end); blank if "
                                                         "not measured", ge=0, le=10_000)
    # From the impulse applicator (docs/device.md, "What a fire record means").
    commanded_duration_ms: Optional[float] = outcome(label="Commanded pull duration", unit="ms",
                                                     hint="what the applicator was set to", entered=False,
                                                     ge=0, le=10_000)
    mcu_edge_interval_ms: Optional[float] = outcome(label="MCU edge interval", unit="ms",
                                                    hint="the applicator timing its own output edges; not a "
                                                         "measurement of the pull", entered=False, ge=0, le=10_000)
    load_onset_ms: Optional[float] = outcome(label="Load-cell onset", unit="ms",
                                             hint="first sample above the threshold, after release", entered=False,
                                             ge=0, le=10_000)
    load_end_ms: Optional[float] = outcome(label="Load-cell end", unit="ms",
                                           hint="last sample above the threshold, after release", entered=False,
                                           ge=0, le=10_000)
    mean_force_n: Optional[float] = outcome(label="Mean force during the pull", unit="N",
                                            hint="load-cell samples above the threshold", entered=False,
                                            ge=0, le=5000)
    measured_impulse_ns: Optional[float] = outcome(label="Measured impulse", unit="N·s",
                                                   hint="load cell, integral of F dt", entered=False,
                                                   ge=-5000, le=5000)
    not_measured_reason: Optional[str] = outcome(label="Not measured because",
                                                 hint="why the load-cell fields are empty", entered=False)


class LoggedRecord(RecordBase):
    """Fields of a record whose outcomes may be measured from a log (rotation and walk trials)."""

    log_sha256: Optional[str] = outcome(label="Log sha256", entered=False)
    log_file: Optional[str] = outcome(label="Log copy in the campaign", entered=False)
    window_s: Optional[tuple[float, float]] = outcome(label="Window of the log", unit="s",
                                                      hint="the command's start and end in the log's seconds",
                                                      entered=False)
    log_method: Optional[str] = outcome(label="How the log was measured", entered=False)


class RotationRecord(LoggedRecord):
    """Outcome of a rotation trial: angular error (actual - commanded) and drift."""

    test: Literal["rotation"] = TestName.ROTATION.value
    actual_rotation_deg: Optional[float] = outcome(
        label="Actual rotation", unit="deg", hint="counter-clockwise +; blank to give the angle error instead",
        ask="optional", tolerance=2.0, sheet="Actual rotation (deg)", ge=-36000, le=36000)
    angle_error_deg: Optional[float] = outcome(
        label="Angle error (actual - commanded)", unit="deg", hint="blank when the actual rotation is given",
        ask="optional", required_for=(TestName.ROTATION,), tolerance=2.0, sheet="Angle error (deg)", ge=-3600, le=3600)
    drift_m: Optional[float] = outcome(label="Drift of the furthest foot outside the circle", unit="m",
                                       hint="0 if inside", ask="required", required_for=(TestName.ROTATION,),
                                       suspicious_above=5.0, tolerance=0.02, sheet="Drift (m)", ge=0)

    @field_validator("angle_error_deg", "actual_rotation_deg", "drift_m")
    @classmethod
    def _fin(cls, v, info):
        if info.field_name == "drift_m" and v is not None and v > 20:
            raise ValueError(f"{v} m of drift is impossible for an in-place rotation (is it in cm?)")
        return _finite(v, info.field_name)



class WalkRecord(LoggedRecord):
    """Outcome of a walk (velocity and/or energy trial)."""

    test: Literal["velocity", "energy"] = TestName.VELOCITY.value
    distance_m: Optional[float] = outcome(label="Distance along the command", unit="m",
                                          hint="negative if it went backwards", ask="required",
                                          required_for=(TestName.VELOCITY, TestName.ENERGY), tolerance=0.05,
                                          sheet="Distance (m)", ge=-1000, le=1000)
    lateral_offset_m: Optional[float] = outcome(label="Sideways offset", unit="m", hint="left +; blank if not measured",
                                                ask="optional", tolerance=0.05, sheet="Lateral offset (m)",
                                                ge=-1000, le=1000)
    positive_work_j: Optional[float] = outcome(label="Positive motor work", unit="J",
                                               hint="computed from the motor log when one is given",
                                               required_for=(TestName.ENERGY,), ge=0, le=1e7)
    work_definition: Optional[str] = outcome(label="Work definition", hint="how the work was computed from the log",
                                             entered=False)

    @field_validator("distance_m", "lateral_offset_m", "positive_work_j")
    @classmethod
    def _fin(cls, v, info):
        return _finite(v, info.field_name)



Record = Annotated[Union[PushRecord, RotationRecord, WalkRecord], Field(discriminator="test")]
RECORD_TYPES = {TestName.PUSH: PushRecord, TestName.ROTATION: RotationRecord, TestName.VELOCITY: WalkRecord,
                TestName.ENERGY: WalkRecord}
