"""Reading roadrunner's Digit hardware logs (``logdata_part<k>.pkl`` written by ``digit_udp.py``).

Each part is a pickle of nested dicts of lists. Two clocks share one time base:

- per policy step (~50 Hz): ``time`` and ``input`` (the network inputs by name, among
  them the operator's ``x-velocity``, ``y-velocity`` and ``turn-rate`` commands);
- per LLAPI sample (~2 kHz): ``llapi`` → ``time``, ``motor/torque``,
  ``motor/velocity``, ``motor/power`` (each keyed by LLAPI motor names, legs first).

Parts are concatenated in the order of k. A command holds from its policy step until the
next one, so every LLAPI sample gets the command of the latest policy step at or before
it; the robot walks where any command component exceeds a small threshold.

Pickles can run code when loaded, and can describe far more than their bytes: each part is
loaded by :mod:`sawbench.logs.pickle_part`, in a process of its own with its CPU time and
memory bounded, with an unpickler that refuses every type but dicts, lists and numbers; a
part is refused beyond :data:`~sawbench.logs.limits.MAX_WHOLE_LOG_BYTES`.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from .limits import check_whole_log
from .motorlog import STAND, WALK, MotorLog

PART_PATTERN = re.compile(r"logdata_part(\d+)\.pkl$")


def part_files(path: Path) -> list[Path]:
    """The logdata_part<k>.pkl files of a roadrunner log (a file, or its folder), in part order."""
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise ValidationError(f"{path}: no such file or folder")
    found = [(int(m.group(1)), p) for p in path.iterdir() if (m := PART_PATTERN.search(p.name))]
    if not found:
        names = sorted(p.name for p in path.iterdir())[:10]
        raise ValidationError(f"{path}: no logdata_part<k>.pkl files in this folder; it holds: "
                              f"{', '.join(names) or 'nothing'}")
    found.sort()
    numbers = [k for k, _ in found]
    expected = list(range(numbers[0], numbers[0] + len(numbers)))
    if numbers != expected:
        missing = sorted(set(expected) - set(numbers))
        raise ValidationError(f"{path}: log parts are not consecutive: missing logdata_part{missing[0]}.pkl "
                              f"(found parts {', '.join(map(str, numbers))})")
    return [p for _, p in found]


def _read_part(path: Path, motors: list[str] | None) -> dict:
    """One part's channels as arrays, read by :mod:`sawbench.logs.pickle_part` in a process of its own."""
    from .pickle_part import PartError, read_part_bounded
    check_whole_log(path)
    try:
        return read_part_bounded(path, motors)
    except PartError as exc:
        raise ValidationError(str(exc)) from None


def read_roadrunner_log(path_or_dir: str | Path, walk_threshold: float = 1e-3) -> MotorLog:
    """Read a roadrunner Digit hardware log: one ``logdata_part<k>.pkl`` or the folder of all parts.

    Motors keep the LLAPI names and order. The command channel is derived from the
    policy-rate ``x-velocity``/``y-velocity``/``turn-rate`` inputs: ``walk`` where any
    has magnitude above ``walk_threshold`` (m/s, rad/s), ``stand`` elsewhere and before
    the first policy step. Without those inputs the log has no command channel and the
    walking window must be given.
    """
    path = Path(path_or_dir)
    files = part_files(path)
    parts, motors = [], None
    for f in files:
        part = _read_part(f, motors)
        motors = part["motors"]
        parts.append(part)
    sizes = np.array([p["time"].size for p in parts])
    offsets = np.concatenate(([0], np.cumsum(sizes)))

    def locate(row: int) -> str:
        k = int(np.searchsorted(offsets, row, side="right")) - 1
        return f"{files[k].name} llapi sample {row - offsets[k]}"

    time_s = np.concatenate([p["time"] for p in parts])
    has_power = all("power" in p for p in parts)
    command = None
    if all("policy_time" in p for p in parts):
        pt = np.concatenate([p["policy_time"] for p in parts])
        pc = np.concatenate([p["policy_command"] for p in parts])
        if pt.size and np.any(np.diff(pt) <= 0):
            row = int(np.flatnonzero(np.diff(pt) <= 0)[0]) + 1
            raise ValidationError(f"{path}: policy-step time is not strictly increasing at step {row} "
                                  f"({pt[row]:g} s after {pt[row - 1]:g} s)")
        if pt.size and not np.all(np.isfinite(pc)):
            row = int(np.flatnonzero(~np.isfinite(pc).all(axis=1))[0])
            raise ValidationError(f"{path}: non-finite command at policy step {row} (t = {pt[row]:g} s)")
        walking_step = np.abs(pc).max(axis=1) > walk_threshold if pt.size else np.zeros(0, bool)
        step = np.searchsorted(pt, time_s, side="right") - 1
        walking = np.where(step >= 0, walking_step[np.clip(step, 0, None)] if pt.size else False, False)
        command = np.where(walking, WALK, STAND)
    columns = {"time_s": "llapi/time"}
    for m in motors or []:
        columns[f"{m}.torque_nm"] = f"llapi/motor/torque/{m}"
        columns[f"{m}.velocity_rad_s"] = f"llapi/motor/velocity/{m}"
        if has_power:
            columns[f"{m}.power_w"] = f"llapi/motor/power/{m}"
    return MotorLog(
        time_s=time_s,
        torque_nm=np.vstack([p["torque"] for p in parts]),
        velocity_rad_s=np.vstack([p["velocity"] for p in parts]),
        power_w=np.vstack([p["power"] for p in parts]) if has_power else None,
        motor_names=list(motors or []), command=command, source=str(path), files=files,
        columns=columns, locate=locate)
