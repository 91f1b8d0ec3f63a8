"""Per-trial traces of simulated trials: what the robot did, sample by sample.

Every simulated trial keeps a *trace*: one Parquet file (zstd) in the campaign,
``traces/<trial_id>.parquet``, in the motor-log layout of ``docs/logs.md`` (``time_s``,
``<motor>.torque_nm``, ``<motor>.velocity_rad_s``, ``command``) plus the base, the joints,
the feet and the push. The layout is documented in ``docs/simulate.md`` (section
"Traces").

Rows:

- one row with the full state at every controller period boundary, at most
  :data:`MAX_FULL_RATE_HZ` a second (a faster controller: every k-th period), and at
  every event (the start and end of each phase: command change, push on/off, a fall,
  the end of the trial);
- inside an energy window (walk command to stand command of a trial that measures
  energy) one row after every physics step, holding time, command, push force and the
  motor columns; the other state columns are NaN there (no per-step kinematics are
  computed). The trial's energy is the sum over these rows, one per physics step
  (:func:`sawbench.sim.energy.step_energy`), so the record's ``positive_work_j`` is the
  trace's energy by construction.

The command and the push force of a row hold from its time until the next row; the
torque of a row is the one the drive applied in the physics step that ended at its time,
its velocity the joint velocity after that step. ``time_s``, the torques and the
velocities are float64 (the energy is summed per physics step from them,
:mod:`sawbench.sim.energy`, so summing the file's rows gives the record's value); every
other number is float32.

:class:`TraceRecorder` buffers rows in preallocated numpy arrays (grown by doubling) and
turns them into Parquet bytes once, at the end of the trial; :func:`write_trace_bytes`
writes them atomically (a temporary file, then a rename).
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ValidationError
from ..logs.motorlog import STAND, WALK, MotorLog

if TYPE_CHECKING:  # pragma: no cover
    from .controller import Command
    from .robot import SimRobot

#: Version of the trace layout (in the file's metadata under ``sawbench.trace``).
TRACE_LAYOUT_VERSION = 2
#: Layouts this version reads (1: torques and velocities in float32).
READABLE_LAYOUTS = (1, 2)
#: Folder of the traces inside a campaign folder.
TRACE_DIR = "traces"
#: Most full-state rows per second (events add their own).
MAX_FULL_RATE_HZ = 100.0
#: Key of the JSON metadata in the Parquet schema.
METADATA_KEY = b"sawbench.trace"

BASE_COLUMNS = ("base.x_m", "base.y_m", "base.z_m", "base.qw", "base.qx", "base.qy", "base.qz",
                "base.vx_m_s", "base.vy_m_s", "base.vz_m_s", "base.wx_rad_s", "base.wy_rad_s", "base.wz_rad_s")
COMMAND_COLUMNS = ("command.vx_m_s", "command.vy_m_s", "command.yaw_rate_rad_s")
PUSH_COLUMNS = ("push.fx_n", "push.fy_n", "push.fz_n")


def trace_relpath(trial_id: str) -> str:
    """The trace's path inside the campaign folder: ``traces/<trial_id>.parquet``."""
    if not trial_id or "/" in trial_id or "\\" in trial_id or trial_id.startswith("."):
        raise ValidationError(f"trial id {trial_id!r} cannot name a trace file")
    return f"{TRACE_DIR}/{trial_id}.parquet"


def trace_path(campaign_dir: str | Path, trial_id: str) -> Path:
    """The trace file of ``trial_id`` in ``campaign_dir`` (it may not exist)."""
    return Path(campaign_dir) / trace_relpath(trial_id)


# ---------------------------------------------------------------------------------------
# Recording
# ---------------------------------------------------------------------------------------

class TraceRecorder:
    """Rows of one trial, buffered in preallocated arrays (see the module docstring)."""

    def __init__(self, robot: "SimRobot", capacity: int = 1024, max_rate_hz: float = MAX_FULL_RATE_HZ):
        self.max_rate_hz = float(max_rate_hz)
        self.motors = _motor_names(robot.actuator_names())
        self.joints = robot.joint_names()
        self.feet = robot.foot_names()
        self.physics_dt_s = float(robot.physics_dt_s)
        self.meta: dict[str, Any] = {}
        self.n = 0
        m, f, f32 = len(self.motors), len(self.feet), np.float32
        self._arrays = {
            "time": np.zeros(capacity), "command": np.zeros((capacity, 3), f32),
            "push": np.zeros((capacity, 3), f32), "base": np.zeros((capacity, len(BASE_COLUMNS)), f32),
            "position": np.zeros((capacity, m), f32), "velocity": np.zeros((capacity, m)),
            "torque": np.zeros((capacity, m)), "contact": np.zeros((capacity, f), f32),
        }
        self._bind()

    def _bind(self) -> None:
        a = self._arrays
        self._time, self._command, self._push = a["time"], a["command"], a["push"]
        self._base, self._position, self._velocity = a["base"], a["position"], a["velocity"]
        self._torque, self._contact = a["torque"], a["contact"]

    def reserve(self, rows: int) -> None:
        """Make room for ``rows`` more rows (capacity doubles as needed)."""
        need = self.n + int(rows)
        cap = self._time.shape[0]
        if need <= cap:
            return
        while cap < need:
            cap *= 2
        for key, arr in self._arrays.items():
            grown = np.zeros((cap,) + arr.shape[1:], arr.dtype)
            grown[:self.n] = arr[:self.n]
            self._arrays[key] = grown
        self._bind()

    def _row(self, time_s: float) -> int:
        """Index of the row for ``time_s``: the last one when it has that time, else a new one."""
        if self.n and self._time[self.n - 1] == time_s:
            return self.n - 1
        self.reserve(1)
        self.n += 1
        return self.n - 1

    def sample(self, robot: "SimRobot", time_s: float, command: "Command", push_force_n) -> None:
        """A full row at ``time_s`` (replaces the last row when it has the same time)."""
        i = self._row(time_s)
        d = robot.data
        self._time[i] = time_s
        self._command[i] = (command.vx_m_s, command.vy_m_s, command.yaw_rate_rad_s)
        self._push[i] = 0.0 if push_force_n is None else push_force_n
        b = self._base[i]
        b[0:3] = d.xpos[robot.base_id]
        b[3:7] = d.xquat[robot.base_id]
        b[7:13] = robot.base_velocity()
        self._position[i] = d.qpos[robot.qpos_idx]
        self._velocity[i] = d.qvel[robot.qvel_idx]
        self._torque[i] = robot.drive.torque_nm
        self._contact[i] = robot.foot_contacts()

    def dense_at(self, times_s: np.ndarray, torque: np.ndarray, velocity_after: np.ndarray,
                 command: "Command", push_force_n) -> None:
        """Rows at ``times_s`` (one per physics step) with motor columns only; the state is NaN."""
        k = len(times_s)
        self.reserve(k)
        lo, hi = self.n, self.n + k
        self._time[lo:hi] = times_s
        self._command[lo:hi] = (command.vx_m_s, command.vy_m_s, command.yaw_rate_rad_s)
        self._push[lo:hi] = 0.0 if push_force_n is None else push_force_n
        self._base[lo:hi] = np.nan
        self._position[lo:hi] = np.nan
        self._contact[lo:hi] = np.nan
        self._torque[lo:hi] = torque
        self._velocity[lo:hi] = velocity_after
        self.n = hi

    # -- views ---------------------------------------------------------------------------

    @property
    def time_s(self) -> np.ndarray:
        """Row times (s), a view."""
        return self._time[:self.n]

    def matrix(self, kind: str) -> np.ndarray:
        """(rows, motors) view of ``torque_nm``, ``velocity_rad_s`` or ``position_rad``."""
        arrays = {"torque_nm": self._torque, "velocity_rad_s": self._velocity, "position_rad": self._position}
        return arrays[kind][:self.n]

    def motor_log(self, source: str = "<trace>") -> MotorLog:
        """The trace as a :class:`~sawbench.logs.MotorLog` (the hardware log's form)."""
        n = self.n
        moving = np.any(self._command[:n] != 0.0, axis=1)
        return MotorLog(time_s=self._time[:n].copy(), torque_nm=self._torque[:n].astype(float),
                        velocity_rad_s=self._velocity[:n].astype(float), motor_names=list(self.motors),
                        command=np.where(moving, WALK, STAND), source=source)

    def table(self):
        """The rows as a pyarrow Table in the documented layout, with the metadata."""
        import pyarrow as pa

        n = self.n
        cols: dict[str, Any] = {"time_s": self._time[:n]}
        moving = np.any(self._command[:n] != 0.0, axis=1)
        cols["command"] = pa.array(np.where(moving, WALK, STAND)).dictionary_encode()
        for j, name in enumerate(COMMAND_COLUMNS):
            cols[name] = self._command[:n, j]
        for j, name in enumerate(BASE_COLUMNS):
            cols[name] = self._base[:n, j]
        for j, motor in enumerate(self.motors):
            cols[f"{motor}.position_rad"] = self._position[:n, j]
            cols[f"{motor}.velocity_rad_s"] = self._velocity[:n, j]
            cols[f"{motor}.torque_nm"] = self._torque[:n, j]
        for j, foot in enumerate(self.feet):
            cols[f"{foot}.contact"] = self._contact[:n, j]
        for j, name in enumerate(PUSH_COLUMNS):
            cols[name] = self._push[:n, j]
        meta = {"layout": TRACE_LAYOUT_VERSION, "motors": self.motors, "joints": self.joints, "feet": self.feet,
                "physics_dt_s": self.physics_dt_s, **self.meta}
        table = pa.table(cols)
        return table.replace_schema_metadata({METADATA_KEY: json.dumps(meta, sort_keys=True).encode()})

    def to_parquet_bytes(self) -> bytes:
        """The trace as the bytes of a zstd-compressed Parquet file."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = self.table()
        floats = [name for name in table.column_names if name != "command"]
        sink = pa.BufferOutputStream()
        # Byte-stream split before zstd packs float samples about a third smaller.
        pq.write_table(table, sink, compression="zstd", use_dictionary=["command"], use_byte_stream_split=floats)
        return sink.getvalue().to_pybytes()


def _motor_names(names: list[str]) -> list[str]:
    """Actuator names usable as column prefixes (an unnamed actuator becomes ``actuator<i>``)."""
    out = [n if n else f"actuator{i}" for i, n in enumerate(names)]
    if len(set(out)) != len(out):
        raise ValidationError(f"actuator names repeat ({', '.join(out)}); a trace needs one name per motor")
    return out


# ---------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------

def write_trace_bytes(campaign_dir: str | Path, trial_id: str, data: bytes) -> tuple[str, str]:
    """Write a trace atomically; returns (campaign-relative path, SHA-256 of the bytes).

    The bytes go to a temporary file in ``traces/`` that is renamed over the final name
    only once complete, so a failed or interrupted write leaves no partial trace.
    """
    rel = trace_relpath(trial_id)
    final = Path(campaign_dir) / rel
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".parquet", dir=final.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes it private; a trace is as readable as any new file
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return rel, hashlib.sha256(data).hexdigest()


@dataclass
class Trace:
    """A trace read back from its file: the columns as numpy arrays, and the metadata."""

    path: Path
    columns: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def time_s(self) -> np.ndarray:
        """Row times (s)."""
        return self.columns["time_s"]

    @property
    def motors(self) -> list[str]:
        """Motor (actuator) names, in controller order."""
        return list(self.meta.get("motors", []))

    @property
    def physics_dt_s(self) -> float:
        """The physics time step (s)."""
        return float(self.meta["physics_dt_s"])

    @property
    def feet(self) -> list[str]:
        """Foot names."""
        return list(self.meta.get("feet", []))

    def matrix(self, kind: str) -> np.ndarray:
        """(n, motors) array of ``<motor>.<kind>`` (``torque_nm``, ``velocity_rad_s``, ``position_rad``)."""
        return np.column_stack([self.columns[f"{m}.{kind}"] for m in self.motors])

    def full_rows(self) -> np.ndarray:
        """Mask of the rows that carry the full state (not only the motor columns)."""
        return np.isfinite(self.columns["base.z_m"])

    def motor_log(self) -> MotorLog:
        """The motor part as a :class:`~sawbench.logs.MotorLog`."""
        return MotorLog(time_s=self.time_s, torque_nm=self.matrix("torque_nm").astype(float),
                        velocity_rad_s=self.matrix("velocity_rad_s").astype(float), motor_names=self.motors,
                        command=np.asarray(self.columns["command"]), source=str(self.path), files=[self.path])

    def series(self):
        """The trace as a :class:`sawbench.logs.mcap_export.RobotSeries` (joints by joint name)."""
        from ..logs.mcap_export import RobotSeries

        c = self.columns
        joints = list(self.meta.get("joints") or [])
        if len(set(joints)) != len(self.motors):
            joints = self.motors   # several actuators on one joint: name them by actuator
        return RobotSeries(
            time_s=self.time_s, joints=joints, position=self.matrix("position_rad"),
            velocity=self.matrix("velocity_rad_s"), effort=self.matrix("torque_nm"),
            base=np.column_stack([c[n] for n in BASE_COLUMNS]), command=np.column_stack([c[n] for n in COMMAND_COLUMNS]),
            push=np.column_stack([c[n] for n in PUSH_COLUMNS]), contacts={f: c[f"{f}.contact"] for f in self.feet})


def export_trace_mcap(trace: Trace, out: str | Path) -> Path:
    """Write ``trace`` as MCAP (``.mcap`` file, else a rosbag2 folder) with ROS 2 messages.

    See :mod:`sawbench.logs.mcap_export` for the topics; message times are the trace's
    seconds from zero (simulated time).
    """
    from ..logs.mcap_export import write_robot_mcap

    return write_robot_mcap(trace.series(), out)


def load_trial_trace(campaign_dir: str | Path, trial_id: str) -> Trace:
    """The trace of ``trial_id`` in a campaign; a clear error when the trial has none."""
    from ..campaign import load_campaign

    campaign = load_campaign(campaign_dir)
    campaign.trial(trial_id)   # an unknown id raises with suggestions
    path = trace_path(campaign.path, trial_id)
    if not path.is_file():
        raise ValidationError(f"{path}: trial {trial_id} has no trace (not simulated yet, simulated with "
                              "--no-traces, or not run by the stop rule)")
    return read_trace(path)


def read_trace(path: str | Path) -> Trace:
    """Read a trace file (see the layout in ``docs/simulate.md``)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = Path(path)
    if not p.is_file():
        raise ValidationError(f"{p}: no such trace file")
    try:
        table = pq.read_table(p)
    except (pa.ArrowException, OSError) as exc:
        raise ValidationError(f"{p}: not a readable Parquet trace: {exc}") from None
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise ValidationError(f"{p}: not a sawbench trace (no {METADATA_KEY.decode()} metadata)")
    meta = json.loads(raw)
    if meta.get("layout") not in READABLE_LAYOUTS:
        raise ValidationError(f"{p}: trace layout {meta.get('layout')!r}; this sawbench reads layouts "
                              f"{', '.join(map(str, READABLE_LAYOUTS))}")
    cols = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_dictionary(col.type):
            col = col.cast(pa.string())
        cols[name] = col.to_numpy(zero_copy_only=False)
    return Trace(p, cols, meta)
