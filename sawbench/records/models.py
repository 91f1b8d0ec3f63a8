"""Trial records: one pydantic model per test, sharing a base.

A record is one version of a trial's outcome. Corrections add a new version with a
reason; the latest version is current. Values are range-checked so that unit slips
(radians for degrees, centimetres for metres) are refused with an explanation.
"""
from __future__ import annotations

import math
from datetime import datetime, timezone
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

RECORD_SCHEMA_VERSION = 1
Status = Literal["done", "not_run", "aborted", "invalid"]
Source = Literal["hardware", "sim"]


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

    def _need(self, *names: str) -> None:
        if self.status == "done":
            missing = [n for n in names if getattr(self, n) is None]
            if missing:
                raise ValueError(f"a done {self.test} trial needs {', '.join(missing)}")


def _finite(v, name):
    if v is not None and not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v}")
    return v


class PushRecord(RecordBase):
    """Outcome of a push trial: did the robot fall?"""

    test: Literal["push"] = "push"
    fell: Optional[bool] = None
    steps_taken: Optional[int] = Field(None, ge=0, le=100)
    measured_force_n: Optional[float] = Field(None, ge=0, le=5000)
    measured_duration_ms: Optional[float] = Field(None, ge=0, le=10_000)

    @model_validator(mode="after")
    def _done(self):
        self._need("fell")
        return self


class RotationRecord(RecordBase):
    """Outcome of a rotation trial: angular error (actual - commanded) and drift."""

    test: Literal["rotation"] = "rotation"
    angle_error_deg: Optional[float] = Field(None, ge=-3600, le=3600)
    actual_rotation_deg: Optional[float] = Field(None, ge=-36000, le=36000)
    drift_m: Optional[float] = Field(None, ge=0)

    @field_validator("angle_error_deg", "actual_rotation_deg", "drift_m")
    @classmethod
    def _fin(cls, v, info):
        if info.field_name == "drift_m" and v is not None and v > 20:
            raise ValueError(f"{v} m of drift is impossible for an in-place rotation (is it in cm?)")
        return _finite(v, info.field_name)

    @model_validator(mode="after")
    def _done(self):
        self._need("angle_error_deg", "drift_m")
        return self


class WalkRecord(RecordBase):
    """Outcome of a walk (velocity and/or energy trial)."""

    test: Literal["velocity", "energy"] = "velocity"
    distance_m: Optional[float] = Field(None, ge=-1000, le=1000)
    lateral_offset_m: Optional[float] = Field(None, ge=-1000, le=1000)
    positive_work_j: Optional[float] = Field(None, ge=0, le=1e7)
    work_definition: Optional[str] = None
    log_sha256: Optional[str] = None
    log_file: Optional[str] = None
    window_s: Optional[tuple[float, float]] = None

    @field_validator("distance_m", "lateral_offset_m", "positive_work_j")
    @classmethod
    def _fin(cls, v, info):
        return _finite(v, info.field_name)

    @model_validator(mode="after")
    def _done(self):
        self._need("distance_m")
        if self.status == "done" and self.test == "energy":
            self._need("positive_work_j")
        return self


Record = Annotated[Union[PushRecord, RotationRecord, WalkRecord], Field(discriminator="test")]
RECORD_TYPES = {"push": PushRecord, "rotation": RotationRecord, "velocity": WalkRecord, "energy": WalkRecord}

#: The outcome fields a person enters, per test (the columns of results.csv).
OUTCOME_FIELDS = {
    "push": ["fell", "steps_taken", "measured_force_n", "measured_duration_ms"],
    "rotation": ["angle_error_deg", "actual_rotation_deg", "drift_m"],
    "velocity": ["distance_m", "lateral_offset_m", "positive_work_j"],
    "energy": ["distance_m", "lateral_offset_m", "positive_work_j"],
}
