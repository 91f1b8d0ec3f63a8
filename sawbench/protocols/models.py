"""Pydantic models of the four protocol kinds (push, rotation, velocity, energy).

Field names carry their units. Defaults are the paper's; see ``protocols/*.yaml`` for
the sentence of the paper each default comes from.
"""
from __future__ import annotations

import math
import re
from typing import Annotated, Literal, Optional, Union

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_serializer, model_validator

from ..trials.trial import TestName

#: Standard gravity, used to turn a hung weight into a force (F = m·g).
G_M_S2 = 9.80665
#: Schema version written by this sawbench; older versions are upgraded on load
#: (see :func:`sawbench.protocols.loader.upgrade_protocol_data`).
PROTOCOL_SCHEMA_VERSION = 2

Direction = Literal["+x", "-x", "+y", "-y"]
DIRECTIONS: tuple[str, ...] = ("+x", "-x", "+y", "-y")


class Strict(BaseModel):
    """Base of every protocol model: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _check_name(v: str) -> str:
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}", v):
        raise ValueError(f"name {v!r}: use up to 64 letters, digits, '_', '.' and '-', starting with a letter "
                         "or digit (it becomes part of file names)")
    return v


#: Protocol names become part of file names and ids.
ProtocolName = Annotated[str, AfterValidator(_check_name)]


#: What ``rerun_aborted`` means, in every protocol.
RERUN_ABORTED_DESCRIPTION = ("Offer an aborted trial again after the last planned repeat of its condition, so the "
                             "condition still gets its planned number of runs (the re-run is a correction of the "
                             "aborted record).")

#: ``settle_s`` has one meaning in every protocol, on hardware and in simulation.
SETTLE_DESCRIPTION = ("Standing time between the stand command that starts the trial and the {what}, "
                      "on hardware and in simulation.")


class SimSettings(Strict):
    """Seeded per-trial variation used by ``sawbench simulate`` (ignored on hardware).

    Schema 1 also had ``settle_s`` here; it is now the protocol's own ``settle_s``.
    """

    init_qpos_noise: float = Field(0.002, ge=0, le=0.1, description="Std of Gaussian noise added to the joint positions of the standing pose (rad or m).")
    push_onset_jitter_s: float = Field(0.2, ge=0, le=5, description="Push onset drawn uniformly in [0, jitter] after settling.")
    friction_range: tuple[float, float] = Field((0.9, 1.1), description="Floor friction scale drawn uniformly from this range.")
    mass_scale_range: tuple[float, float] = Field((0.97, 1.03), description="Link mass scale drawn uniformly from this range.")
    delay_steps_range: tuple[int, int] = Field((0, 0), description="Extra actuation delay in physics steps, drawn uniformly (inclusive).")

    @field_validator("friction_range", "mass_scale_range", "delay_steps_range")
    @classmethod
    def _ordered(cls, v):
        lo, hi = v
        if lo > hi or lo < 0:
            raise ValueError(f"expected [low, high] with 0 <= low <= high, got {list(v)}")
        return v


class Force(Strict):
    """One force level: either a force in newtons or a weight to hang in kilograms."""

    force_n: Optional[float] = Field(None, gt=0, le=2000)
    mass_kg: Optional[float] = Field(None, gt=0, le=200)

    @model_validator(mode="after")
    def _one_of(self):
        if (self.force_n is None) == (self.mass_kg is None):
            raise ValueError("give exactly one of force_n or mass_kg")
        return self

    @property
    def newtons(self) -> float:
        """The force the robot feels, F = m·g for a hung weight."""
        return self.force_n if self.force_n is not None else self.mass_kg * G_M_S2


def _check_ms(d: float) -> float:
    if d <= 0:
        raise ValueError(f"duration {d} ms must be positive")
    if d < 10:
        raise ValueError(f"duration {d} looks like seconds; durations_ms is in milliseconds (e.g. {d * 1000:g})")
    if d > 10_000:
        raise ValueError(f"duration {d} ms is longer than 10 s; is it in microseconds?")
    return d


def _check_s(d: float) -> float:
    if d <= 0:
        raise ValueError(f"duration {d} s must be positive")
    if d > 1000:
        raise ValueError(f"{d} looks like milliseconds; this field is in seconds")
    return d


def _no_repeats(values: list) -> list:
    if len(set(values)) != len(values):
        raise ValueError(f"values repeat: {values}")
    return values


DurationMs = Annotated[float, AfterValidator(_check_ms)]
DurationS = Annotated[float, AfterValidator(_check_s)]


class PushSearch(Strict):
    """Adaptive search for the push boundary (simulation only; see docs/search.md).

    Per direction x duration, QUEST+ places each next push where it is most informative
    about the force at which survival crosses 50 %, inside the protocol's force range and
    its safety limit, until the J50 interval is narrow enough or the budget is spent.
    """

    method: Literal["quest_plus"] = Field("quest_plus", description="How the next push is chosen: QUEST+ (Watson 2017), minimum expected posterior entropy.")
    budget: int = Field(ge=2, le=1000, strict=True, description="Most trials per direction x duration.")
    min_trials: int = Field(4, ge=1, le=1000, strict=True, description="Fewest trials per direction x duration before the width rule may stop the search (default: 4, or the budget if smaller).")
    stop_width_ns: float = Field(gt=0, le=1000, description="Stop when the 95 % credible interval of J50 is narrower than this (N·s).")
    lapse: float = Field(0.02, ge=0, le=0.2, description="Fixed lapse rate: success probability runs from 1 - lapse (weak pushes) to lapse (strong pushes).")
    force_step_n: float = Field(2.0, gt=0, le=100, description="Spacing of the forces the search may choose from (N).")
    targets: Annotated[list[float], AfterValidator(_no_repeats)] = Field(
        default_factory=lambda: [0.5, 0.9], min_length=1, max_length=10,
        description="Success probabilities whose impulses are reported with credible intervals.")

    @field_validator("targets")
    @classmethod
    def _probabilities(cls, v):
        for p in v:
            if not 0 < p < 1:
                raise ValueError(f"target {p}: a success probability strictly between 0 and 1 (e.g. 0.5, 0.9)")
        return v

    @model_validator(mode="before")
    @classmethod
    def _default_min_trials(cls, data):
        # 4, or the budget when that is smaller (a budget of 2 or 3 needs no min_trials of its own)
        if isinstance(data, dict) and data.get("min_trials") is None and isinstance(data.get("budget"), int):
            data = {**data, "min_trials": min(4, data["budget"])}
        return data

    @model_validator(mode="after")
    def _min_within_budget(self):
        if self.min_trials > self.budget:
            raise ValueError(f"min_trials {self.min_trials} is larger than budget {self.budget}")
        return self


class PushProtocol(Strict):
    """Impulse pushes while standing (paper Metric 1, standing fall percentage)."""

    schema_version: int = PROTOCOL_SCHEMA_VERSION
    test: Literal["push"] = TestName.PUSH.value
    name: ProtocolName = TestName.PUSH.value
    description: str = ""
    directions: Annotated[list[Direction], AfterValidator(_no_repeats)] = Field(
        default_factory=lambda: list(DIRECTIONS), min_length=1)
    forces: list[Force] = Field(min_length=1)
    durations_ms: Annotated[list[DurationMs], AfterValidator(_no_repeats)] = Field(min_length=1)
    trials_per_condition: int = Field(5, ge=1, le=100, strict=True)
    stop_rule: Literal["first_failure", "none", "escalation"] = "first_failure"
    order: Literal["ascending_impulse", "random"] = "ascending_impulse"
    rope_height_m: float = Field(1.22, gt=0, le=3)
    max_impulse_ns: float = Field(130.0, gt=0, description="Safety limit: a condition with a larger impulse is refused.")
    settle_s: float = Field(3.0, ge=0, le=120, description=SETTLE_DESCRIPTION.format(what="push"))
    recovery_window_s: float = Field(5.0, gt=0, le=120, description="Time after the push in which a fall counts.")
    rerun_aborted: bool = Field(True, description=RERUN_ABORTED_DESCRIPTION)
    sim: SimSettings = Field(default_factory=SimSettings)
    search: Optional[PushSearch] = Field(None, description="Adaptive boundary search in simulation instead of the grid; the forces give its range.")

    @model_serializer(mode="wrap")
    def _without_absent_search(self, handler):
        # A protocol without a search dumps (and hashes) exactly as before the field existed.
        data = handler(self)
        if self.search is None and isinstance(data, dict):
            data.pop("search", None)
        return data

    @model_validator(mode="after")
    def _search_has_a_range(self):
        if self.search is not None:
            forces = sorted(f.newtons for f in self.forces)
            if len(forces) < 2:
                raise ValueError("search: needs at least two forces (the lowest and highest give the search range)")
            if self.search.force_step_n >= forces[-1] - forces[0]:
                raise ValueError(f"search.force_step_n {self.search.force_step_n:g} N is not smaller than the force "
                                 f"range {forces[0]:g} to {forces[-1]:g} N")
        return self

    @model_validator(mode="after")
    def _safety(self):
        longest = max(self.durations_ms)
        for f in self.forces:  # the first condition over the limit in protocol order, in O(forces + durations)
            if f.newtons * longest / 1000.0 <= self.max_impulse_ns + 1e-9:
                continue
            for d in self.durations_ms:
                j = f.newtons * d / 1000.0
                if j > self.max_impulse_ns + 1e-9:
                    raise ValueError(
                        f"impulse {f.newtons:.1f} N x {d:g} ms = {j:.1f} N·s exceeds the safety limit "
                        f"max_impulse_ns = {self.max_impulse_ns:g}; remove the condition or raise the limit deliberately"
                    )
        if self.stop_rule == "escalation" and self.order != "ascending_impulse":
            raise ValueError("stop_rule 'escalation' needs order 'ascending_impulse' (stronger impulses must come later)")
        forces = [round(f.newtons, 6) for f in self.forces]
        if len(set(forces)) != len(forces):
            raise ValueError(f"forces repeat: {forces} N")
        return self


class RotationProtocol(Strict):
    """In-place rotation accuracy (paper Metrics 2 and 3: angular error and lateral drift)."""

    schema_version: int = PROTOCOL_SCHEMA_VERSION
    test: Literal["rotation"] = TestName.ROTATION.value
    name: ProtocolName = TestName.ROTATION.value
    description: str = ""
    omega_rad_s: float = Field(0.5, description="Commanded yaw rate, counter-clockwise positive.")
    durations_s: Annotated[list[DurationS], AfterValidator(_no_repeats)] = Field(
        default_factory=lambda: [1.0, 5.0, 30.0], min_length=1)
    circle_diameter_m: float = Field(0.6096, gt=0, le=10)
    trials: int = Field(5, ge=1, le=100, strict=True)
    settle_s: float = Field(3.0, ge=0, le=120, description=SETTLE_DESCRIPTION.format(what="yaw-rate command"))
    settle_after_s: float = Field(3.0, ge=0, le=120, description="Standing time after the stand command before measuring.")
    rerun_aborted: bool = Field(True, description=RERUN_ABORTED_DESCRIPTION)
    sim: SimSettings = Field(default_factory=SimSettings)

    @field_validator("omega_rad_s")
    @classmethod
    def _omega(cls, v):
        if v == 0 or abs(v) > 5:
            raise ValueError(f"yaw rate {v} rad/s: expected a non-zero rate of at most 5 rad/s (is it in deg/s?)")
        return v



class Walk(Strict):
    """A commanded walk: from standing, velocity (vx, vy) for duration_s, then stand."""

    velocity_x_m_s: float = Field(1.0, ge=-3, le=3)
    velocity_y_m_s: float = Field(0.0, ge=-3, le=3)
    duration_s: DurationS = Field(10.0, le=600)
    trials: int = Field(5, ge=1, le=100, strict=True)
    settle_s: float = Field(3.0, ge=0, le=120, description=SETTLE_DESCRIPTION.format(what="velocity command"))
    settle_after_s: float = Field(3.0, ge=0, le=120, description="Standing time after the stand command before measuring.")
    rerun_aborted: bool = Field(True, description=RERUN_ABORTED_DESCRIPTION)

    @model_validator(mode="after")
    def _moving(self):
        if self.velocity_x_m_s == 0 and self.velocity_y_m_s == 0:
            raise ValueError("velocity_x_m_s and velocity_y_m_s are both 0: a walk needs a velocity")
        return self

    @property
    def speed_m_s(self) -> float:
        """Magnitude of the commanded velocity."""
        return math.hypot(self.velocity_x_m_s, self.velocity_y_m_s)

    def same_walk(self, other: "Walk") -> bool:
        """True when both describe the same commanded walk (so one trial serves both)."""
        return (self.velocity_x_m_s, self.velocity_y_m_s, self.duration_s) == (
            other.velocity_x_m_s, other.velocity_y_m_s, other.duration_s)


class VelocityProtocol(Walk):
    """Velocity accuracy (paper Metric 4): distance travelled vs d_c = v·Δt."""

    schema_version: int = PROTOCOL_SCHEMA_VERSION
    test: Literal["velocity"] = TestName.VELOCITY.value
    name: ProtocolName = TestName.VELOCITY.value
    description: str = ""
    sim: SimSettings = Field(default_factory=SimSettings)


class EnergyProtocol(Walk):
    """Energy efficiency (paper Metric 5): positive motor work per metre travelled."""

    schema_version: int = PROTOCOL_SCHEMA_VERSION
    test: Literal["energy"] = TestName.ENERGY.value
    name: ProtocolName = TestName.ENERGY.value
    description: str = ""
    work_definition: Literal["positive_per_joint", "net", "absolute"] = "positive_per_joint"
    required_channels: list[str] = Field(default_factory=lambda: ["time_s", "*.torque_nm", "*.velocity_rad_s"])
    share_velocity_walk: bool = Field(True, description="Measure on the velocity trials when the campaign has the same walk.")
    sim: SimSettings = Field(default_factory=SimSettings)


Protocol = Annotated[Union[PushProtocol, RotationProtocol, VelocityProtocol, EnergyProtocol], Field(discriminator="test")]
PROTOCOL_TYPES = {TestName.PUSH: PushProtocol, TestName.ROTATION: RotationProtocol, TestName.VELOCITY: VelocityProtocol,
                  TestName.ENERGY: EnergyProtocol}
