"""The log-format description: how the columns of a motor log map onto sawbench's channels.

A log in the default layout needs no description: a ``time_s`` column and, per motor
``M``, the columns ``M.torque_nm`` and ``M.velocity_rad_s`` (optionally a ``command``
column holding ``stand`` / ``walk``). Any other layout is described by a small YAML
file validated by :class:`LogFormat` (see ``docs/logs.md``)::

    schema_version: 1
    time: {column: t, unit: ms}
    torque: {pattern: "tau_{motor}", unit: mN*m}
    velocity: {pattern: "dq_{motor}", unit: deg/s}
    command: {column: mode, walk: ["1"], stand: ["0"]}

Bags and MCAP files are read through the topic map ``ros:`` (:class:`RosSpec`); the
rotation, distance and drift come from a pose source ``pose:`` (:class:`PoseSpec`: an
odometry topic, tf frames, or a motion-capture CSV).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..yamlio import load_yaml, validate_document

LOG_FORMAT_SCHEMA_VERSION = 1

# Multipliers from each accepted unit name to SI (s, N·m, rad/s, W).
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
TORQUE_UNITS = {"N*m": 1.0, "mN*m": 1e-3}
VELOCITY_UNITS = {"rad/s": 1.0, "deg/s": 3.141592653589793 / 180.0, "rpm": 2.0 * 3.141592653589793 / 60.0}
POWER_UNITS = {"W": 1.0, "mW": 1e-3, "kW": 1e3}

MOTOR_PLACEHOLDER = "{motor}"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TimeSpec(_Strict):
    """The time column: its name and unit."""

    column: str = "time_s"
    unit: Literal["s", "ms", "us", "ns"] = "s"

    @property
    def scale_to_s(self) -> float:
        """Multiplier from the column's values to seconds."""
        return TIME_UNITS[self.unit]


class _ChannelSpec(_Strict):
    pattern: str
    scale: float = Field(1.0, gt=0, description="Extra multiplier applied after the unit (e.g. a torque constant).")

    @field_validator("pattern")
    @classmethod
    def _one_placeholder(cls, value: str) -> str:
        if value.count(MOTOR_PLACEHOLDER) != 1:
            raise ValueError(f"must contain {MOTOR_PLACEHOLDER} exactly once, got {value!r}")
        return value

    def column_for(self, motor: str) -> str:
        """The column name of this channel for ``motor``."""
        return self.pattern.replace(MOTOR_PLACEHOLDER, motor)

    def match(self, column: str) -> str | None:
        """The motor name if ``column`` fits the pattern, else None."""
        head, tail = self.pattern.split(MOTOR_PLACEHOLDER)
        found = re.fullmatch(re.escape(head) + "(.+)" + re.escape(tail), column)
        return found.group(1) if found else None


class TorqueSpec(_ChannelSpec):
    """Per-motor torque columns (joint/output side)."""

    pattern: str = "{motor}.torque_nm"
    unit: Literal["N*m", "mN*m"] = "N*m"

    @property
    def scale_to_si(self) -> float:
        """Multiplier from the column's values to N·m."""
        return TORQUE_UNITS[self.unit] * self.scale


class VelocitySpec(_ChannelSpec):
    """Per-motor angular velocity columns (same side as the torque)."""

    pattern: str = "{motor}.velocity_rad_s"
    unit: Literal["rad/s", "deg/s", "rpm"] = "rad/s"

    @property
    def scale_to_si(self) -> float:
        """Multiplier from the column's values to rad/s."""
        return VELOCITY_UNITS[self.unit] * self.scale


class PowerSpec(_ChannelSpec):
    """Per-motor mechanical power columns (τ·ω, signed), for logs without torque/velocity."""

    pattern: str = "{motor}.power_w"
    unit: Literal["W", "mW", "kW"] = "W"

    @property
    def scale_to_si(self) -> float:
        """Multiplier from the column's values to W."""
        return POWER_UNITS[self.unit] * self.scale


class MotorColumns(_Strict):
    """Explicit column names of one motor: torque and velocity, or power."""

    torque: str | None = None
    velocity: str | None = None
    power: str | None = None


class CommandSpec(_Strict):
    """The command column and which of its values mean walk and stand."""

    column: str = "command"
    walk: list[str] = Field(default_factory=lambda: ["walk"], min_length=1)
    stand: list[str] = Field(default_factory=lambda: ["stand"], min_length=1)
    required: bool = Field(False, description="Fail when the column is absent (else the window must be given).")

    @model_validator(mode="after")
    def _disjoint(self) -> CommandSpec:
        both = set(self.walk) & set(self.stand)
        if both:
            raise ValueError(f"values {sorted(both)} are listed under both walk and stand")
        return self


class EffortSpec(_Strict):
    """The unit of ``sensor_msgs/JointState.effort`` (joint torque by ROS convention)."""

    unit: Literal["N*m", "mN*m"] = "N*m"
    scale: float = Field(1.0, gt=0, description="Extra multiplier after the unit (e.g. a torque constant for current).")

    @property
    def scale_to_si(self) -> float:
        """Multiplier from the message's values to N·m."""
        return TORQUE_UNITS[self.unit] * self.scale


class CommandTopicSpec(_Strict):
    """The velocity-command topic (``geometry_msgs/Twist`` or ``TwistStamped``) the window comes from.

    A message commands motion ("walk") when the absolute value of ``linear.x``,
    ``linear.y`` or ``angular.z`` exceeds ``threshold`` (m/s or rad/s); else it commands
    standing. The command holds until the next message.
    """

    topic: str = "/cmd_vel"
    threshold: float = Field(0.001, ge=0)
    required: bool = Field(False, description="Fail when the topic is absent (else the window must be given).")


class RosSpec(_Strict):
    """Topics of a ROS 1 / ROS 2 bag or MCAP file (the topic map)."""

    joint_states: str | None = Field("/joint_states", description="sensor_msgs/JointState topic (None: no energy).")
    joints: list[str] | None = Field(None, min_length=1,
                                     description="Joint names or globs to sum the work over (default: every joint "
                                                 "that has effort and velocity).")
    effort: EffortSpec = Field(default_factory=EffortSpec)
    velocity_unit: Literal["rad/s", "deg/s", "rpm"] = "rad/s"
    stamp: Literal["header", "receive"] = Field(
        "header", description="Time of a message: its header.stamp, or when the recorder received it.")
    publisher: str | None = Field(
        None, description="The publisher of joint_states to read when several publish the same joints: a ROS 1 "
                          "caller id (e.g. /robot_driver), or 'connection N' as the error message lists them.")
    command: CommandTopicSpec | None = Field(default_factory=CommandTopicSpec)

    @property
    def velocity_scale_to_si(self) -> float:
        """Multiplier from JointState.velocity to rad/s."""
        return VELOCITY_UNITS[self.velocity_unit]


POSE_SOURCES = ("odometry", "tf", "mocap")
POSITION_UNITS = {"m": 1.0, "mm": 1e-3}


class PoseSpec(_Strict):
    """Where the base pose (and the feet, for drift) come from.

    ``odometry``: a ``nav_msgs/Odometry`` (or ``geometry_msgs/PoseStamped``) topic of a bag; the
    feet, if given, are pose topics too (a motion-capture system publishes one per rigid body).
    ``tf``: frames of ``/tf`` and ``/tf_static`` in a bag, resolved into ``world``.
    ``mocap``: a motion-capture CSV file (columns ``<body>.x``, ``.y``, ``.z`` and the base's
    orientation; see docs/logs.md).
    """

    source: Literal["odometry", "tf", "mocap"]
    topic: str = Field("/odom", description="odometry: the Odometry or PoseStamped topic.")
    tf_topics: list[str] = Field(default_factory=lambda: ["/tf", "/tf_static"], min_length=1)
    world: str | None = Field(None, description="tf: the fixed frame positions are measured in (e.g. odom, map).")
    base: str | None = Field(None, description="tf: the base frame; mocap: the base body's column prefix.")
    feet: list[str] = Field(default_factory=list,
                            description="Whose positions give drift: tf frames (tf), mocap bodies (mocap), or per-body "
                                        "pose topics of the bag (odometry), e.g. /mocap/left_foot/pose.")
    time: TimeSpec = Field(default_factory=TimeSpec, description="mocap: the time column.")
    position_unit: Literal["m", "mm"] = Field("m", description="mocap: unit of the position columns.")
    heading: Literal["quaternion", "yaw_deg", "yaw_rad"] = Field(
        "quaternion", description="mocap: the base's orientation as <base>.qx/.qy/.qz/.qw or <base>.yaw_deg/_rad.")

    @model_validator(mode="after")
    def _needs(self) -> PoseSpec:
        if self.source in ("tf", "mocap") and not self.base:
            raise ValueError(f"base: a {self.source} pose source needs the base frame or body name")
        if self.source == "tf" and not self.world:
            raise ValueError("world: a tf pose source needs the fixed frame to measure in (e.g. odom or map)")
        if self.source == "odometry" and any(not f.startswith("/") for f in self.feet):
            raise ValueError("feet: with an odometry source the feet are pose topics of the bag (PoseStamped or "
                             "Odometry, e.g. a motion-capture system's /mocap/left_foot/pose), starting with '/'")
        return self

    @property
    def position_scale_to_m(self) -> float:
        """Multiplier from the mocap position columns to metres."""
        return POSITION_UNITS[self.position_unit]


class LogFormat(_Strict):
    """How to read a motor log: the columns, their units, and the command column.

    ``work_from`` selects the source of per-motor power: ``torque_velocity`` (τ·ω, the
    paper's definition) or ``power`` (a logged per-motor power column). Motors are found
    by matching the column names against the torque (or power) pattern, unless
    ``motors`` lists them explicitly, in which case the patterns are not used.
    """

    schema_version: int = LOG_FORMAT_SCHEMA_VERSION
    time: TimeSpec = Field(default_factory=TimeSpec)
    work_from: Literal["torque_velocity", "power"] = "torque_velocity"
    torque: TorqueSpec = Field(default_factory=TorqueSpec)
    velocity: VelocitySpec = Field(default_factory=VelocitySpec)
    power: PowerSpec = Field(default_factory=PowerSpec)
    motors: dict[str, MotorColumns] | None = None
    command: CommandSpec | None = Field(default_factory=CommandSpec)
    ros: RosSpec = Field(default_factory=RosSpec, description="Topic map of bag and MCAP logs.")
    pose: PoseSpec | None = Field(None, description="Source of the base pose and feet (rotation, distance, drift).")
    energy: bool = Field(True, description="False: the log holds no motor samples, and a walk planned to measure "
                                           "energy is stored without it (said in the record's log_method).")

    @model_validator(mode="after")
    def _explicit_motors_complete(self) -> LogFormat:
        if self.motors is not None:
            if not self.motors:
                raise ValueError("motors: the explicit map is empty; list at least one motor or remove it")
            for name, cols in self.motors.items():
                if self.work_from == "power" and cols.power is None:
                    raise ValueError(f"motors.{name}: work_from is 'power' but no power column is given")
                if self.work_from == "torque_velocity" and (cols.torque is None or cols.velocity is None):
                    raise ValueError(f"motors.{name}: needs both a torque and a velocity column "
                                     "(or set work_from: power and give a power column)")
        if self.schema_version > LOG_FORMAT_SCHEMA_VERSION:
            raise ValueError(f"schema_version {self.schema_version} is newer than this sawbench understands "
                             f"({LOG_FORMAT_SCHEMA_VERSION}); upgrade sawbench")
        return self


DEFAULT_LOG_FORMAT = LogFormat()


def load_log_format(path: str | Path) -> LogFormat:
    """Read and validate a log-format YAML file.

    Raises :class:`~sawbench.errors.ValidationError` with ``file:line: field: message``
    problems when the description is invalid.
    """
    data, lines = load_yaml(path)
    if data is None:
        data = {}
    return validate_document(LogFormat, data, str(path), lines, "log format")
