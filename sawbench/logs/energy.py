"""The energy of one walk from its motor log (paper Metric 5): read, check, integrate."""
from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict

from ..errors import ValidationError
from ..store import files_sha256  # noqa: F401 (the one hash of a log's files, re-exported)
from .formats import LogFormat, load_log_format
from .motorlog import MotorLog
from .readers import log_kind, read_motor_log, read_roadrunner_log
from .work import WORK_DEFINITIONS, WorkDefinition, per_joint_work, work_from_power

DEFAULT_MAX_GAP_FACTOR = 10.0


class EnergyResult(BaseModel):
    """The work of the motors over the walking window of one log."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    work_j: float
    definition: WorkDefinition
    window_s: tuple[float, float]
    window_from: str  # "given" or "command"
    n_samples: int  # log samples inside the window (ends included)
    motors: list[str]
    per_motor_j: dict[str, float]
    log_path: str
    log_sha256: str

    @property
    def duration_s(self) -> float:
        """Length of the window in s."""
        return self.window_s[1] - self.window_s[0]

    @property
    def mean_power_w(self) -> float:
        """Average power over the window (work / duration) in W."""
        return self.work_j / self.duration_s

    def record_fields(self) -> dict:
        """The energy fields of a velocity/energy trial record.

        The record's ``positive_work_j`` holds the work under ``work_definition``.
        """
        return {"positive_work_j": self.work_j, "work_definition": self.definition,
                "log_sha256": self.log_sha256, "window_s": [self.window_s[0], self.window_s[1]]}


def parse_window(text: str, field: str = "--window") -> tuple[float, float]:
    """Parse a ``START:END`` (or ``START,END``) window in seconds, as given to ``--window``.

    ``field`` names the input in the error (``--window``, a CSV column, a form field).
    """
    parts = [p.strip() for p in str(text).replace(":", ",").split(",")]
    try:
        if len(parts) != 2:
            raise ValueError
        start, end = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValidationError(f"{field}: expected START:END in seconds (e.g. 12.5:22.5), got {text!r}") from None
    if not (math.isfinite(start) and math.isfinite(end)):
        raise ValidationError(f"{field}: START and END must be finite numbers, got {text!r}")
    if not end > start:
        raise ValidationError(f"{field}: END must be after START, got {text!r}")
    return start, end


def _bag_motor_log(path: str | Path, fmt: LogFormat | None) -> MotorLog:
    """The one motor group of a bag, with the command topic as its command channel."""
    from .rosbag import read_bag

    bag = read_bag(path, fmt)
    if len(bag.motor_groups) != 1:
        raise ValidationError(f"{path}: the joints of {bag.joint_topic} are sampled at {len(bag.motor_groups)} "
                              "different sets of times; read the bag with sawbench.logs.read_log_data")
    log = bag.motor_groups[0]
    if bag.command is not None:
        # Each joint sample takes the latest command at or before it (standing before the first).
        k = np.searchsorted(bag.command.time_s, log.time_s, side="right") - 1
        labels = np.asarray(bag.command.command)
        log.command = np.where(k >= 0, labels[np.clip(k, 0, None)], "stand")
    return log


def read_log(path: str | Path, fmt: LogFormat | str | Path | None = None) -> MotorLog:
    """Read any supported motor log: CSV, Parquet, a roadrunner pickle (file or folder), or a bag.

    A bag (ROS 1 ``.bag``, rosbag2 ``.db3``/``.mcap`` file or folder) gives its joint states
    as one :class:`MotorLog` when every joint is sampled at the same times (else use
    :func:`sawbench.logs.read_log_data`), with the command topic as its command channel.
    """
    from .rosbag import is_bag

    if fmt is not None and not isinstance(fmt, LogFormat):
        fmt = load_log_format(fmt)
    if is_bag(path):
        return _bag_motor_log(path, fmt)
    if log_kind(path) == "roadrunner":
        if fmt is not None:
            raise ValidationError(f"{path}: a log-format description applies to CSV/Parquet logs, "
                                  "not to roadrunner logs (their layout is fixed)")
        return read_roadrunner_log(path)
    return read_motor_log(path, fmt)


def _check_window(log: MotorLog, window: tuple[float, float], origin: str) -> None:
    start, end = window
    t0, t1 = float(log.time_s[0]), float(log.time_s[-1])
    if not (math.isfinite(start) and math.isfinite(end)):
        raise ValidationError(f"{log.source}: window ({start}, {end}) must be finite numbers of seconds")
    if not end > start:
        raise ValidationError(f"{log.source}: empty window: end {end:g} s is not after start {start:g} s ({origin})")
    if start < t0 or end > t1:
        raise ValidationError(f"{log.source}: window [{start:g}, {end:g}] s ({origin}) lies outside the log's "
                              f"time span [{t0:g}, {t1:g}] s")


def energy_of_log(log: MotorLog, window_s: tuple[float, float] | None = None,
                  definition: WorkDefinition = "positive_per_joint", required_channels: list[str] | None = None,
                  motors: list[str] | None = None, max_gap_factor: float | None = DEFAULT_MAX_GAP_FACTOR,
                  log_sha256: str | None = None) -> EnergyResult:
    """Work of an already-read log over ``window_s`` (or the walk in its command channel).

    Only the rows that bracket the window are checked for NaNs and gaps: a bad value
    elsewhere cannot change the result.
    """
    if definition not in WORK_DEFINITIONS:
        raise ValidationError(f"unknown work definition {definition!r}; expected one of {', '.join(WORK_DEFINITIONS)}")
    if required_channels:
        log.require_channels(list(required_channels))
    if motors is not None:
        log = log.select_motors(list(motors))
    if window_s is None:
        window, origin = log.walking_window(), "command"
    else:
        window, origin = (float(window_s[0]), float(window_s[1])), "given"
    _check_window(log, window, "from the command channel" if origin == "command" else "as given")
    t = log.time_s
    inside_lo = int(np.searchsorted(t, window[0], side="left"))
    inside_hi = int(np.searchsorted(t, window[1], side="right"))
    if inside_hi - inside_lo < 1:
        raise ValidationError(f"{log.source}: empty window: no log sample lies in [{window[0]:g}, {window[1]:g}] s")
    rows = slice(max(inside_lo - 1, 0), min(inside_hi + 1, log.n_samples))
    log.check_finite(rows)
    log.check_gaps(rows, max_gap_factor)
    if log.torque_nm is not None and log.velocity_rad_s is not None:
        per_motor = per_joint_work(t, log.torque_nm, log.velocity_rad_s, definition, window)
    else:
        per_motor = work_from_power(t, log.power(), definition, window)
    return EnergyResult(
        work_j=math.fsum(per_motor), definition=definition, window_s=window, window_from=origin,
        n_samples=inside_hi - inside_lo, motors=list(log.motor_names),
        per_motor_j={m: float(w) for m, w in zip(log.motor_names, per_motor)},
        log_path=log.source, log_sha256=log_sha256 if log_sha256 is not None else files_sha256(log.files))


def compute_energy(path: str | Path, window_s: tuple[float, float] | None = None,
                   definition: WorkDefinition = "positive_per_joint", fmt: LogFormat | str | Path | None = None,
                   required_channels: list[str] | None = None, *, motors: list[str] | None = None,
                   max_gap_factor: float | None = DEFAULT_MAX_GAP_FACTOR) -> EnergyResult:
    """Energy of the walk recorded in the log at ``path`` (CSV, Parquet, roadrunner or a bag).

    ``window_s`` (start, end) in the log's seconds; None takes the walk from the log's
    command channel. ``definition`` is ``positive_per_joint`` (the paper's positive
    work, default), ``net`` or ``absolute``. ``fmt`` is a :class:`LogFormat` or the path
    of its YAML. ``required_channels`` are canonical channel names or globs (e.g.
    ``"*.torque_nm"``) that must be present; ``motors`` restricts the sum to those
    motors. A time step longer than ``max_gap_factor`` × the median step inside the
    window is an error (None accepts any gap).
    """
    from .rosbag import is_bag

    if is_bag(path):
        return _bag_energy(path, window_s, definition, fmt, required_channels, motors, max_gap_factor)
    log = read_log(path, fmt)
    return energy_of_log(log, window_s, definition, required_channels, motors, max_gap_factor)


def _bag_energy(path: str | Path, window_s: tuple[float, float] | None, definition: WorkDefinition,
                fmt: LogFormat | str | Path | None, required_channels: list[str] | None, motors: list[str] | None,
                max_gap_factor: float | None) -> EnergyResult:
    """:func:`compute_energy` of a bag: every motor group over one window (given, or from the command topic)."""
    from .rosbag import read_bag

    if fmt is not None and not isinstance(fmt, LogFormat):
        fmt = load_log_format(fmt)
    bag = read_bag(path, fmt, window_s=window_s if window_s is not None else "command")
    if window_s is not None:
        window, origin = (float(window_s[0]), float(window_s[1])), "given"
    elif bag.command is None:
        raise ValidationError(f"{path}: the log has no command topic to find the motion in; give the window "
                              "explicitly (--window START:END in seconds)")
    else:
        window, origin = bag.command.walking_window(), "command"
    groups = bag.motor_groups
    if motors is not None:
        known = {m for g in groups for m in g.motor_names}
        if set(motors) - known:
            raise ValidationError(f"{path}: unknown motor(s) {', '.join(sorted(set(motors) - known))}; the bag "
                                  f"has: {', '.join(sorted(known))}")
        groups = [g.select_motors([m for m in motors if m in g.motor_names]) for g in groups
                  if any(m in g.motor_names for m in motors)]
    result = energy_of_groups(groups, window, definition, required_channels, max_gap_factor,
                              files_sha256([bag.path]), str(path))
    return result.model_copy(update={"window_from": origin})


def energy_of_groups(groups: list[MotorLog], window_s: tuple[float, float], definition: WorkDefinition,
                     required_channels: list[str] | None, max_gap_factor: float | None, sha256: str,
                     source: str) -> EnergyResult:
    """Sum the work of motor groups sampled at different times over one window.

    Each group is checked and integrated on its own samples (:func:`energy_of_log`); the
    result lists every motor. ``n_samples`` is that of the most densely sampled group.
    """
    parts = [energy_of_log(g, window_s, definition, required_channels, None, max_gap_factor, log_sha256=sha256)
             for g in groups]
    per_motor: dict[str, float] = {}
    for p in parts:
        per_motor.update(p.per_motor_j)
    return EnergyResult(work_j=math.fsum(p.work_j for p in parts), definition=definition,
                        window_s=parts[0].window_s, window_from="given", n_samples=max(p.n_samples for p in parts),
                        motors=list(per_motor), per_motor_j=per_motor, log_path=source, log_sha256=sha256)
