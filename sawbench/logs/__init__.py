"""Logs as labs record them: motor logs for the energy (paper Metric 5), bags and MCAP, pose logs.

Typical use::

    from sawbench.logs import compute_energy
    result = compute_energy("walk_01.parquet", window_s=(12.0, 22.0))
    result.work_j, result.per_motor_j

See ``docs/logs.md`` for the default layout, the log-format YAML and the definitions.
"""
from .energy import (
    EnergyResult,
    compute_energy,
    energy_of_log,
    files_sha256,
    parse_window,
    read_log,
)
from .formats import DEFAULT_LOG_FORMAT, LogFormat, load_log_format
from .motorlog import MotorLog
from .pose import PoseResult, PoseTrack, measure_rotation, measure_walk, read_mocap_csv
from .rosbag import BagLog, is_bag, read_bag
from .sources import LogData, read_log_data, stored_log_path
from .readers import log_kind, read_motor_log, read_roadrunner_log
from .work import WORK_DEFINITIONS, integrate_work, per_joint_work, work_from_power

__all__ = [
    "BagLog",
    "LogData",
    "PoseResult",
    "PoseTrack",
    "is_bag",
    "measure_rotation",
    "measure_walk",
    "read_bag",
    "read_log_data",
    "read_mocap_csv",
    "stored_log_path",
    "DEFAULT_LOG_FORMAT",
    "WORK_DEFINITIONS",
    "EnergyResult",
    "LogFormat",
    "MotorLog",
    "compute_energy",
    "energy_of_log",
    "files_sha256",
    "integrate_work",
    "load_log_format",
    "log_kind",
    "parse_window",
    "per_joint_work",
    "read_log",
    "read_motor_log",
    "read_roadrunner_log",
    "work_from_power",
]
