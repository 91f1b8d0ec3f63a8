"""Pose logs: the base's path (and the feet) measure the rotation and velocity tests.

A :class:`PoseTrack` is the base's ground-plane position and heading over time, plus,
for drift, a way to get the foot points at a given time. It comes from a motion-capture
CSV (:func:`read_mocap_csv`), a ``nav_msgs/Odometry`` topic or ``/tf`` frames of a bag
(:mod:`sawbench.logs.rosbag`). :func:`measure_walk` and :func:`measure_rotation` then
apply the definitions of :mod:`sawbench.logs.measure`, the same functions the simulation
uses, over the trial's window:

- the window starts at the motion command (the command topic or column, or ``--window``)
  and the measurement ends ``settle_after_s`` after the stand command, as the simulation
  and the paper's operator measure once the robot stands still (earlier when the pose
  stream ends first; the record's method says so);
- the base pose at a time between samples is interpolated linearly (position and
  unwrapped yaw).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from . import measure
from .formats import PoseSpec
from .motorlog import STAND, WALK, MotorLog, check_time_increasing, find_gaps

#: A step longer than this many median steps inside the window is lost data.
DEFAULT_MAX_GAP_FACTOR = 10.0
#: Yaw samples further apart than this cannot be unwrapped reliably.
MAX_YAW_STEP_RAD = 0.75 * math.pi

FeetAt = Callable[[float], dict[str, np.ndarray]]


@dataclass
class PoseTrack:
    """The base's ground-plane path: ``time_s`` (n,), ``xy_m`` (n, 2), ``yaw_rad`` (n,) (wrapped or not).

    ``feet_at(t)`` returns each named foot point's world position (3,) at time ``t`` (None:
    no feet, so no drift). ``description`` says where the poses came from (for the record).
    """

    time_s: np.ndarray
    xy_m: np.ndarray
    yaw_rad: np.ndarray
    source: str
    description: str
    feet_at: FeetAt | None = None
    foot_names: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        check_time_increasing(self.time_s, self.source, "base pose time")
        self.yaw_unwrapped = np.unwrap(np.asarray(self.yaw_rad, dtype=float))

    def xy_at(self, t: float) -> np.ndarray:
        """Base position (2,) at ``t``, linear between samples."""
        return np.array([np.interp(t, self.time_s, self.xy_m[:, 0]), np.interp(t, self.time_s, self.xy_m[:, 1])])

    def yaw_at(self, t: float) -> float:
        """Unwrapped base yaw (rad) at ``t``, linear between samples."""
        return float(np.interp(t, self.time_s, self.yaw_unwrapped))


@dataclass(frozen=True)
class PoseResult:
    """Outcomes measured from a pose track, with the span and how they were measured."""

    values: dict
    start_s: float
    end_s: float
    method: str


def _span(track: PoseTrack, window_s: tuple[float, float], settle_after_s: float,
          max_gap_factor: float | None) -> tuple[float, float, str]:
    """(start, end, note) of the measurement: the command start to settle_after_s after the stand command."""
    start, stand = float(window_s[0]), float(window_s[1])
    t = track.time_s
    if start < t[0] or stand > t[-1]:
        raise ValidationError(f"{track.source}: the base poses span [{t[0]:g}, {t[-1]:g}] s; the window "
                              f"[{start:g}, {stand:g}] s is not inside it")
    end = min(stand + settle_after_s, float(t[-1]))
    note = f"until {settle_after_s:g} s after the stand command" if end == stand + settle_after_s else \
        f"until the pose stream's end, {end - stand:.3g} s after the stand command (of {settle_after_s:g} s)"
    lo = max(int(np.searchsorted(t, start, side="right")) - 1, 0)
    hi = min(int(np.searchsorted(t, end, side="left")) + 1, t.size)
    median, big = find_gaps(t, lo, hi, max_gap_factor)
    if big.size:
        steps = np.diff(t)
        raise ValidationError(
            f"{track.source}: {big.size} gap(s) in the base poses longer than {max_gap_factor:g} × the median "
            f"step ({median:g} s) inside the measured span", [f"{steps[i]:g} s after t = {t[i]:g} s" for i in big[:5]])
    return start, end, note


def _timing(start: float, end: float, note: str) -> str:
    return f"from {start:.3f} s {note} ({end:.3f} s)"


def measure_walk(track: PoseTrack, window_s: tuple[float, float], vx_m_s: float, vy_m_s: float,
                 settle_after_s: float = 0.0, max_gap_factor: float | None = DEFAULT_MAX_GAP_FACTOR) -> PoseResult:
    """``distance_m`` and ``lateral_offset_m`` of a commanded walk (vx, vy) from the base track.

    The base's displacement from the walk command (``window_s[0]``) to ``settle_after_s``
    after the stand command (``window_s[1]``), projected on the commanded direction in the
    heading frame at the start (:func:`sawbench.logs.measure.walk_displacement`).
    """
    start, end, note = _span(track, window_s, settle_after_s, max_gap_factor)
    distance, lateral = measure.walk_displacement(track.xy_at(start), track.xy_at(end), track.yaw_at(start),
                                                  vx_m_s, vy_m_s)
    return PoseResult({"distance_m": distance, "lateral_offset_m": lateral}, start, end,
                      f"distance_m, lateral_offset_m: base of {track.description}, {_timing(start, end, note)}")


def measure_rotation(track: PoseTrack, window_s: tuple[float, float], circle_diameter_m: float,
                     settle_after_s: float = 0.0, max_gap_factor: float | None = DEFAULT_MAX_GAP_FACTOR
                     ) -> PoseResult:
    """``actual_rotation_deg`` (unwrapped yaw change) and, with feet, ``drift_m`` of an in-place rotation.

    The yaw samples from the rotation command to ``settle_after_s`` after the stand
    command are unwrapped (:func:`sawbench.logs.measure.unwrapped_rotation_deg`); the drift
    is that of the furthest foot point at the end outside the circle of
    ``circle_diameter_m`` centred on the base's start position
    (:func:`sawbench.logs.measure.drift_outside_circle`).
    """
    start, end, note = _span(track, window_s, settle_after_s, max_gap_factor)
    t = track.time_s
    inside = (t > start) & (t < end)
    yaws = np.concatenate(([track.yaw_at(start)], track.yaw_unwrapped[inside], [track.yaw_at(end)]))
    steps = np.abs(np.diff(yaws))
    if steps.size and steps.max() > MAX_YAW_STEP_RAD:
        i = int(np.argmax(steps))
        raise ValidationError(f"{track.source}: the base yaw changes by {math.degrees(steps[i]):.0f} deg between two "
                              "samples; the poses are too sparse to count the turns")
    values = {"actual_rotation_deg": measure.unwrapped_rotation_deg(yaws)}
    method = f"actual_rotation_deg: unwrapped yaw of {track.description}, {_timing(start, end, note)}"
    if track.feet_at is not None and track.foot_names:
        feet = track.feet_at(end)
        points = np.array([feet[name] for name in track.foot_names], dtype=float)
        values["drift_m"] = measure.drift_outside_circle(points, track.xy_at(start), circle_diameter_m / 2.0)
        method += (f"; drift_m: furthest of {', '.join(track.foot_names)} at {end:.3f} s outside the "
                   f"{circle_diameter_m:g} m circle centred on the base at {start:.3f} s")
    return PoseResult(values, start, end, method)


# ---------------------------------------------------------------------------------------
# Motion-capture CSV
# ---------------------------------------------------------------------------------------

def _positions(source: str, frame, body: str, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows with all three coordinates, positions (k, 3) in m) of one body; blank cells are occluded samples."""
    cols = [f"{body}.{a}" for a in "xyz"]
    missing = [c for c in cols if c not in frame.columns]
    if missing:
        raise ValidationError(f"{source}: missing column(s) {', '.join(missing)} of body {body!r}; the file has: "
                              + ", ".join(list(frame.columns)[:12]) + (", ..." if frame.shape[1] > 12 else ""))
    xyz = frame[cols].to_numpy(dtype=float) * scale
    seen = np.all(np.isfinite(xyz), axis=1)
    if seen.sum() < 2:
        raise ValidationError(f"{source}: body {body!r} is seen in fewer than 2 samples")
    return seen, xyz


def _interp_at(source: str, name: str, times: np.ndarray, values: np.ndarray, t: float) -> np.ndarray:
    if t < times[0] or t > times[-1]:
        raise ValidationError(f"{source}: {name} is seen only from {times[0]:g} to {times[-1]:g} s, not at {t:g} s")
    return np.array([np.interp(t, times, values[:, k]) for k in range(values.shape[1])])


def read_mocap_csv(path: str | Path, spec: PoseSpec, command_column: str | None = None,
                   walk: tuple[str, ...] = ("walk",), stand: tuple[str, ...] = ("stand",)
                   ) -> tuple[PoseTrack, MotorLog | None]:
    """Read a motion-capture CSV: (the base track with its feet, its command channel or None).

    Layout (one header row): the time column of ``spec.time``; per body ``B`` the
    columns ``B.x``, ``B.y``, ``B.z`` (z up, in ``spec.position_unit``); the base's heading
    as ``<base>.qx``, ``.qy``, ``.qz``, ``.qw`` (``heading: quaternion``) or ``<base>.yaw_deg``
    / ``<base>.yaw_rad``. Blank cells are samples where the body was occluded; those rows
    are left out for that body. ``command_column`` (optional) holds walk/stand labels.
    """
    import pandas as pd

    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ValidationError(f"{path}: no such file")
    try:
        frame = pd.read_csv(path, sep="\t" if path.name.lower().endswith(".tsv") else ",")
    except (ValueError, OSError, UnicodeDecodeError) as exc:
        raise ValidationError(f"{path}: cannot parse as CSV: {exc}") from None
    tcol = spec.time.column
    if tcol not in frame.columns:
        raise ValidationError(f"{path}: no time column {tcol!r}; the file has: " + ", ".join(list(frame.columns)[:12]))
    used = [tcol] + [f"{b}.{a}" for b in [spec.base, *spec.feet] for a in "xyz"]
    used += [f"{spec.base}.q{a}" for a in "xyzw"] if spec.heading == "quaternion" else [f"{spec.base}.{spec.heading}"]
    for col in used:
        if col in frame.columns and not pd.api.types.is_numeric_dtype(frame[col]):
            numbers = pd.to_numeric(frame[col], errors="coerce")
            bad = numbers.isna() & frame[col].notna()
            if bad.any():
                row = int(np.flatnonzero(bad.to_numpy())[0])
                raise ValidationError(f"{path}: column {col!r}: non-numeric value {frame[col].iloc[row]!r} "
                                      f"at line {row + 2}")
            frame[col] = numbers
    time_s = frame[tcol].to_numpy(dtype=float) * spec.time.scale_to_s
    check_time_increasing(time_s, source, tcol, lambda r: f"line {r + 2}")
    scale = spec.position_scale_to_m
    seen, xyz = _positions(source, frame, spec.base, scale)
    if spec.heading == "quaternion":
        qcols = [f"{spec.base}.q{a}" for a in "xyzw"]
        absent = [c for c in qcols if c not in frame.columns]
        if absent:
            raise ValidationError(f"{path}: missing orientation column(s) {', '.join(absent)} (heading: quaternion; "
                                  "set heading: yaw_deg or yaw_rad for a yaw column)")
        q = frame[qcols].to_numpy(dtype=float)
        yaw = measure.yaw_from_quaternion(q[:, 0], q[:, 1], q[:, 2], q[:, 3])
    else:
        ycol = f"{spec.base}.{spec.heading}"
        if ycol not in frame.columns:
            raise ValidationError(f"{path}: missing orientation column {ycol!r}")
        yaw = frame[ycol].to_numpy(dtype=float)
        yaw = np.radians(yaw) if spec.heading == "yaw_deg" else yaw
    seen &= np.isfinite(yaw)
    feet: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for foot in spec.feet:
        ok, fxyz = _positions(source, frame, foot, scale)
        feet[foot] = (time_s[ok], fxyz[ok])

    def feet_at(t: float) -> dict[str, np.ndarray]:
        return {name: _interp_at(source, f"body {name!r}", ft, fp, t) for name, (ft, fp) in feet.items()}

    command = None
    if command_column and command_column in frame.columns:
        labels = frame[command_column].astype(str).str.strip().to_numpy()
        unknown = sorted(set(labels) - set(walk) - set(stand))
        if unknown:
            raise ValidationError(f"{path}: command column {command_column!r}: unknown value(s) {unknown}; expected "
                                  f"walk = {list(walk)} or stand = {list(stand)}")
        command = MotorLog(time_s=time_s, torque_nm=None, velocity_rad_s=None, motor_names=[],
                           command=np.where(np.isin(labels, list(walk)), WALK, STAND), source=source,
                           columns={"time_s": tcol, "command": command_column}, locate=lambda r: f"line {r + 2}")
    track = PoseTrack(time_s[seen], xyz[seen, :2], yaw[seen], source,
                      f"mocap body {spec.base!r} ({path.name})", feet_at if feet else None, list(spec.feet))
    return track, command
