"""Reading roadrunner's Digit hardware logs (``logdata_part<k>.pkl`` written by ``digit_udp.py``).

Each part is a pickle of nested dicts of lists. Two clocks share one time base:

- per policy step (~50 Hz): ``time`` and ``input`` (the network inputs by name, among
  them the operator's ``x-velocity``, ``y-velocity`` and ``turn-rate`` commands);
- per LLAPI sample (~2 kHz): ``llapi`` → ``time``, ``motor/torque``,
  ``motor/velocity``, ``motor/power`` (each keyed by LLAPI motor names, legs first).

Parts are concatenated in the order of k. A command holds from its policy step until the
next one, so every LLAPI sample gets the command of the latest policy step at or before
it; the robot walks where any command component exceeds a small threshold.

Pickles can run code when loaded. These logs hold only dicts, lists and numbers, so they
are loaded with an unpickler that refuses every other type.
"""
from __future__ import annotations

import pickle
import re
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from .motorlog import STAND, WALK, MotorLog

PART_PATTERN = re.compile(r"logdata_part(\d+)\.pkl$")
COMMAND_KEYS = ("x-velocity", "y-velocity", "turn-rate")
MOTOR_KEYS = {"torque": "motor/torque", "velocity": "motor/velocity", "power": "motor/power"}

# Types a log may contain: containers and numbers, and numpy scalars/arrays (the logger
# stores numpy float64 values taken from observation arrays).
_ALLOWED = {
    ("builtins", "dict"), ("builtins", "list"), ("builtins", "float"), ("builtins", "int"),
    ("numpy", "dtype"), ("numpy", "ndarray"),
    ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"),
    ("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct"),
    ("numpy", "float64"), ("numpy", "float32"), ("numpy", "int64"),
}


class _LogUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if (module, name) not in _ALLOWED:
            raise pickle.UnpicklingError(f"refusing to load {module}.{name}: a roadrunner log holds only "
                                         "dicts, lists and numbers")
        return super().find_class(module, name)


def _load_part(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            data = _LogUnpickler(fh).load()
    except FileNotFoundError:
        raise ValidationError(f"{path}: no such file") from None
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError, TypeError,
            ValueError, KeyError, OSError, MemoryError) as exc:
        raise ValidationError(f"{path}: not a readable roadrunner log pickle: {exc}") from None
    if not isinstance(data, dict):
        raise ValidationError(f"{path}: expected a dict at the top of the pickle, got {type(data).__name__}")
    return data


def _get(tree: dict, key: str):
    """``tree[key]``, also accepting the nested form ``tree['motor']['torque']`` for ``motor/torque``."""
    if key in tree:
        return tree[key]
    node = tree
    for part in key.split("/"):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _vector(path: Path, where: str, values) -> np.ndarray:
    if not isinstance(values, (list, tuple, np.ndarray)):
        raise ValidationError(f"{path}: {where}: expected a list of numbers, got {type(values).__name__}")
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        bad = next((v for v in values if not isinstance(v, (int, float, np.number)) or isinstance(v, bool)), None)
        raise ValidationError(f"{path}: {where}: non-numeric value {bad!r}") from None
    if arr.ndim != 1:
        raise ValidationError(f"{path}: {where}: expected a flat list of numbers, got shape {arr.shape}")
    return arr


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
    data = _load_part(path)
    llapi = data.get("llapi")
    if not isinstance(llapi, dict):
        raise ValidationError(f"{path}: no 'llapi' channel (found keys: {', '.join(map(str, data))}); "
                              "this needs a roadrunner log written with LLAPI state logging")
    if "time" not in llapi:
        raise ValidationError(f"{path}: missing channel llapi/time (found: {', '.join(map(str, llapi))})")
    t = _vector(path, "llapi/time", llapi["time"])
    out: dict = {"time": t}
    for kind, key in MOTOR_KEYS.items():
        table = _get(llapi, key)
        if table is None:
            if kind == "power":
                continue
            raise ValidationError(f"{path}: missing channel llapi/{key} (found: {', '.join(map(str, llapi))})")
        if not isinstance(table, dict) or not table:
            raise ValidationError(f"{path}: llapi/{key}: expected a dict of per-motor lists")
        names = list(table)
        if motors is None:
            motors = names
        if names != motors:
            missing = [m for m in motors if m not in names]
            extra = [m for m in names if m not in motors]
            raise ValidationError(f"{path}: llapi/{key}: motor names differ from the other channels or parts "
                                  f"(missing: {', '.join(missing) or 'none'}; unexpected: {', '.join(extra) or 'none'})")
        cols = []
        for m in motors:
            v = _vector(path, f"llapi/{key}/{m}", table[m])
            if v.size != t.size:
                raise ValidationError(f"{path}: llapi/{key}/{m} has {v.size} samples but llapi/time has {t.size}")
            cols.append(v)
        out[kind] = np.column_stack(cols) if cols else np.empty((t.size, 0))
    out["motors"] = motors
    inputs = data.get("input")
    if isinstance(inputs, dict) and all(k in inputs for k in COMMAND_KEYS) and "time" in data:
        pt = _vector(path, "time", data["time"])
        cmd = np.column_stack([_vector(path, f"input/{k}", inputs[k]) for k in COMMAND_KEYS]) \
            if pt.size else np.empty((0, 3))
        if cmd.shape[0] != pt.size:
            raise ValidationError(f"{path}: the input commands have {cmd.shape[0]} samples but time has {pt.size}")
        out["policy_time"], out["policy_command"] = pt, cmd
    return out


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
