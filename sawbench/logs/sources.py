"""Any log a lab records, read into what sawbench measures from it.

:func:`read_log_data` takes a motor log (CSV, Parquet, roadrunner), a bag (ROS 1,
rosbag2 sqlite3 or MCAP, or an MCAP file) or a motion-capture CSV (a log format with
``pose: {source: mocap}``) and returns a :class:`LogData`: the motor samples for the
energy, the command channel for the window, the base pose track for rotation, distance
and drift, the file's SHA-256, and notes on what was dropped while reading.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..inputs import check_regular
from ..errors import ValidationError
from .energy import DEFAULT_MAX_GAP_FACTOR, EnergyResult, energy_of_groups, files_sha256, read_log
from .formats import LogFormat, load_log_format
from .limits import check_bag_start, check_whole_log
from .motorlog import MotorLog
from .pose import PoseTrack, read_mocap_csv
from .rosbag import is_bag, read_bag, resolve_bag
from .work import WorkDefinition

WINDOW_HINT = "give the window explicitly (--window START:END in seconds)"


@dataclass
class LogData:
    """What one log file holds for sawbench (see the module docstring)."""

    path: Path
    source: str
    kind: str                      # "motor", "bag" or "mocap"
    sha256: str
    motor_groups: list[MotorLog] = field(default_factory=list)
    command: MotorLog | None = None
    pose: PoseTrack | None = None
    notes: list[str] = field(default_factory=list)
    motors_from: str = ""          # how the record names the motor source, e.g. "/joint_states"
    command_from: str = ""

    def window(self, given: tuple[float, float] | None) -> tuple[tuple[float, float], str]:
        """(window, "given" or "command"): ``given``, else the one motion of the command channel."""
        if given is not None:
            start, end = float(given[0]), float(given[1])
            if not (math.isfinite(start) and math.isfinite(end) and end > start):
                raise ValidationError(f"{self.source}: window ({start}, {end}) must be finite with end after start")
            return (start, end), "given"
        if self.command is None:
            raise ValidationError(f"{self.source}: the log has no command channel or topic to find the motion in; "
                                  + WINDOW_HINT)
        return self.command.walking_window(), "command"

    def energy(self, window_s: tuple[float, float], definition: WorkDefinition = "positive_per_joint",
               required_channels: list[str] | None = None,
               max_gap_factor: float | None = DEFAULT_MAX_GAP_FACTOR) -> EnergyResult:
        """Work over ``window_s`` of every motor group, by the same code as a single CSV log."""
        if not self.motor_groups:
            raise ValidationError(f"{self.source}: the log has no motor samples (torque and velocity) for the energy")
        return energy_of_groups(self.motor_groups, window_s, definition, required_channels, max_gap_factor,
                                self.sha256, self.source)


def _is_mocap(fmt: LogFormat | None) -> bool:
    return fmt is not None and fmt.pose is not None and fmt.pose.source == "mocap"


def read_log_data(path: str | Path, fmt: LogFormat | str | Path | None = None, *,
                  need_motors: bool = True, motors: bool = True,
                  window_s: tuple[float, float] | str | None = None) -> LogData:
    """Read any supported log (see the module docstring) into a :class:`LogData`.

    ``fmt``: a :class:`LogFormat` or the path of its YAML. ``need_motors``: for a bag, a
    missing joint-states topic is an error (False: the bag may hold only poses);
    ``motors=False`` skips a bag's joint states (nothing to measure from them).
    ``window_s``: the energy's window if known, (start, end) or ``"command"``: a bag then
    keeps only the joint samples it needs (:func:`~sawbench.logs.rosbag.read_bag`).
    """
    if fmt is not None and not isinstance(fmt, LogFormat):
        fmt = load_log_format(fmt)
    path = Path(path)
    if not path.is_dir():
        check_regular(path)  # a FIFO or device would block or never end
    if is_bag(path):
        check_bag_start(resolve_bag(path))
    elif path.is_file():
        check_whole_log(path)
    if is_bag(path):
        bag = read_bag(path, fmt, need_joints=need_motors and motors, joints=motors, window_s=window_s)
        spec = (fmt or LogFormat()).ros
        return LogData(path=bag.path, source=str(path), kind="bag", sha256=files_sha256([bag.path]),
                       motor_groups=bag.motor_groups, command=bag.command, pose=bag.pose, notes=bag.notes,
                       motors_from=f"{spec.joint_states} (sensor_msgs/JointState)",
                       command_from=spec.command.topic if spec.command else "")
    if _is_mocap(fmt):
        command_col = fmt.command.column if fmt.command else None
        track, command = read_mocap_csv(path, fmt.pose, command_col, tuple(fmt.command.walk) if fmt.command else (),
                                        tuple(fmt.command.stand) if fmt.command else ())
        return LogData(path=path, source=str(path), kind="mocap", sha256=files_sha256([path]), command=command,
                       pose=track, command_from=f"column {command_col!r}" if command is not None else "")
    if fmt is not None and fmt.pose is not None:
        raise ValidationError(f"{path}: pose source {fmt.pose.source!r} is read from a bag (.bag, .mcap, .db3 or a "
                              "rosbag2 folder); a CSV pose log needs pose.source: mocap")
    log = read_log(path, fmt)
    return LogData(path=path, source=str(path), kind="motor", sha256=files_sha256(log.files), motor_groups=[log],
                   command=log if log.command is not None else None, motors_from=f"{path.name}",
                   command_from=f"column {log.column_of('command')!r}" if log.command is not None else "")


def stored_log_path(path: str | Path) -> Path:
    """The file the campaign keeps a copy of for ``path`` (a rosbag2 folder: its storage file)."""
    return resolve_bag(path) if is_bag(path) else Path(path)


def stored_log_files(path: str | Path) -> list[Path] | None:
    """The files of a folder log, in the order its hash covers them (None for a single file)."""
    p = stored_log_path(path)
    if not p.is_dir():
        return None
    from .roadrunner import part_files
    return part_files(p)
