"""One roadrunner pickle part, read in a process of its own with its CPU time and memory bounded.

A pickle can describe far more than its bytes: a list holding itself twice, nested sixty
times, is 2^60 numbers in a few hundred bytes; a tuple like it used as a dict key is hashed
through every one of them while it is loaded, inside the unpickler, where nothing can stop
it; a numpy array can ask for gigabytes from a dozen bytes. So the part is loaded by this
file in a child process (forked, or where forking is not safe, this file run as a script:
``python -I pickle_part.py PART OUT_DIR [MOTORS_JSON]``) that limits its own CPU time (:func:`cpu_budget_s`, by the part's size) and address
space (:func:`memory_budget`) before it reads a byte, and sends back only arrays of numbers
(``OUT_DIR/part.npz``, read without pickle) and the motor names. Within the child nothing of
the pickle is walked: only the channels a log defines are read, each converted number by
number (``array.array``, which refuses a nested value at once), and messages show keys and
values cut short. It imports numpy only, so the child starts in a fraction of a second.
"""
from __future__ import annotations

import array
import json
import os
import pickle
import reprlib
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

COMMAND_KEYS = ("x-velocity", "y-velocity", "turn-rate")
MOTOR_KEYS = {"torque": "motor/torque", "velocity": "motor/velocity", "power": "motor/power"}
#: CPU seconds the child may use: a base plus this many per MiB of the part.
CPU_BASE_S, CPU_PER_MIB_S = 2.0, 0.2
#: Memory the child may add to what it needs to start: a base plus this many bytes per byte of the part
#: (a pickled float becomes a Python float and a list slot, about 4 times its size, and then an array).
MEMORY_BASE, MEMORY_PER_BYTE = 512 * 1024 * 1024, 8


class PartError(Exception):
    """The part is not a readable roadrunner log; the message names the file and what is wrong."""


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


_SHORT = reprlib.Repr()
_SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxstring, _SHORT.maxother = 2, 4, 4, 40, 40


def _names(keys) -> str:
    """Up to 20 keys of a pickled dict, each cut short (a key may be anything hashable)."""
    keys = list(keys)
    shown = [k if isinstance(k, str) and len(k) <= 60 else _SHORT.repr(k) for k in keys[:20]]
    return ", ".join(shown) + (f" and {len(keys) - 20} more" if len(keys) > 20 else "")


def _load_part(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            data = _LogUnpickler(fh).load()
    except FileNotFoundError:
        raise PartError(f"{path}: no such file") from None
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError, TypeError,
            ValueError, KeyError, OSError, MemoryError) as exc:
        raise PartError(f"{path}: not a readable roadrunner log pickle: {exc}") from None
    if not isinstance(data, dict):
        raise PartError(f"{path}: expected a dict at the top of the pickle, got {type(data).__name__}")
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
    if isinstance(values, np.ndarray) and values.dtype != object:
        if values.ndim != 1:
            raise PartError(f"{path}: {where}: expected a flat list of numbers, got shape {values.shape}")
        try:
            return values.astype(float)
        except (TypeError, ValueError):
            raise PartError(f"{path}: {where}: not numbers (dtype {values.dtype})") from None
    if not isinstance(values, (list, tuple, np.ndarray)):
        raise PartError(f"{path}: {where}: expected a list of numbers, got {type(values).__name__}")
    try:  # each element converted as one number (a nested list is refused at once, never walked)
        return np.frombuffer(array.array("d", values), dtype=float).copy()
    except (TypeError, ValueError, OverflowError):
        bad = next((v for v in values if not isinstance(v, (int, float, np.number)) or isinstance(v, bool)), None)
        raise PartError(f"{path}: {where}: non-numeric value {_SHORT.repr(bad)}") from None


def read_part(path: Path, motors: list[str] | None) -> dict:
    """One part's channels as arrays (time, torque, velocity, power; policy time and command when
    present) and its motor names; :class:`PartError` for a part that is not a roadrunner log.
    Loads the pickle here: call it through :func:`read_part_bounded`."""
    data = _load_part(path)
    llapi = data.get("llapi")
    if not isinstance(llapi, dict):
        raise PartError(f"{path}: no 'llapi' channel (found keys: {_names(data)}); "
                              "this needs a roadrunner log written with LLAPI state logging")
    if "time" not in llapi:
        raise PartError(f"{path}: missing channel llapi/time (found: {_names(llapi)})")
    t = _vector(path, "llapi/time", llapi["time"])
    out: dict = {"time": t}
    for kind, key in MOTOR_KEYS.items():
        table = _get(llapi, key)
        if table is None:
            if kind == "power":
                continue
            raise PartError(f"{path}: missing channel llapi/{key} (found: {_names(llapi)})")
        if not isinstance(table, dict) or not table:
            raise PartError(f"{path}: llapi/{key}: expected a dict of per-motor lists")
        names = list(table)
        if not all(isinstance(m, str) and len(m) <= 200 for m in names):
            raise PartError(f"{path}: llapi/{key}: expected motor names (text) as keys, got {_names(names)}")
        if motors is None:
            motors = names
        if names != motors:
            missing = [m for m in motors if m not in names]
            extra = [m for m in names if m not in motors]
            raise PartError(f"{path}: llapi/{key}: motor names differ from the other channels or parts "
                                  f"(missing: {', '.join(missing) or 'none'}; unexpected: {', '.join(extra) or 'none'})")
        cols = []
        for m in motors:
            v = _vector(path, f"llapi/{key}/{m}", table[m])
            if v.size != t.size:
                raise PartError(f"{path}: llapi/{key}/{m} has {v.size} samples but llapi/time has {t.size}")
            cols.append(v)
        out[kind] = np.column_stack(cols) if cols else np.empty((t.size, 0))
    out["motors"] = motors
    inputs = data.get("input")
    if isinstance(inputs, dict) and all(k in inputs for k in COMMAND_KEYS) and "time" in data:
        pt = _vector(path, "time", data["time"])
        cmd = np.column_stack([_vector(path, f"input/{k}", inputs[k]) for k in COMMAND_KEYS]) \
            if pt.size else np.empty((0, 3))
        if cmd.shape[0] != pt.size:
            raise PartError(f"{path}: the input commands have {cmd.shape[0]} samples but time has {pt.size}")
        out["policy_time"], out["policy_command"] = pt, cmd
    return out


def cpu_budget_s(size: int) -> int:
    """CPU seconds the child may spend on a part of ``size`` bytes."""
    return int(CPU_BASE_S + CPU_PER_MIB_S * size / (1024 * 1024)) + 1


def memory_budget(size: int) -> int:
    """Bytes of address space the child may add for a part of ``size`` bytes."""
    return MEMORY_BASE + MEMORY_PER_BYTE * size


def _vm_size() -> int | None:
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def _limit_self(size: int) -> None:
    """Bound this (child) process: CPU time, and address space beyond what it already maps."""
    try:
        import resource
    except ImportError:  # no resource limits on this system: the part is read without them
        return
    cpu = cpu_budget_s(size)
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 5))
    base = _vm_size()
    if base is not None:
        limit = base + memory_budget(size)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _child(argv: list[str]) -> int:
    part, out = Path(argv[1]), Path(argv[2])
    motors = json.loads(argv[3]) if len(argv) > 3 else None
    _limit_self(os.stat(part).st_size)
    try:
        result = read_part(part, motors)
    except PartError as exc:
        (out / "error.txt").write_text(str(exc), encoding="utf-8")
        return 0
    except MemoryError:
        (out / "error.txt").write_text(f"{part}: not a readable roadrunner log pickle: it needs more than "
                                       f"{memory_budget(os.stat(part).st_size) >> 20:,} MiB of memory to load "
                                       "(far more than its size: a pickle built to exhaust memory?)",
                                       encoding="utf-8")
        return 0
    motors = result.pop("motors")
    np.savez(out / "part.npz", **result)
    (out / "motors.json").write_text(json.dumps(motors), encoding="utf-8")
    return 0


def _fork_is_safe() -> bool:
    """Whether this process may fork a child to read a part: only where ``fork`` exists and no
    other non-daemon thread runs (a fork copies only the calling thread, and the locks others hold)."""
    import threading
    return hasattr(os, "fork") and all(t.daemon or t is threading.current_thread() for t in threading.enumerate())


def _run_child(path: Path, tmp: str, motors: list[str] | None) -> tuple[int, bytes]:
    """Run :func:`_child` in a forked process if that is safe, else as a fresh interpreter; (exit code, stderr)."""
    argv = [__file__, str(path), tmp] + ([json.dumps(motors)] if motors is not None else [])
    if _fork_is_safe():
        pid = os.fork()
        if pid == 0:  # the child: never returns into the caller's code
            code = 1
            try:
                os.dup2(os.open(os.devnull, os.O_WRONLY), 2)
                code = _child(argv)
            finally:
                os._exit(code)
        _, status = os.waitpid(pid, 0)
        return os.waitstatus_to_exitcode(status), b""
    done = subprocess.run([sys.executable, "-I", *argv], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE)
    return done.returncode, done.stderr


def read_part_bounded(path: Path, motors: list[str] | None) -> dict:
    """:func:`read_part` in a child process with its CPU time and memory bounded (see the module
    docstring); raises :class:`PartError` for a bad part, or one the child could not finish."""
    with tempfile.TemporaryDirectory(prefix="sawbench-pickle-") as tmp:
        code, stderr = _run_child(path, tmp, motors)
        out = Path(tmp)
        if (out / "error.txt").is_file():
            raise PartError((out / "error.txt").read_text(encoding="utf-8"))
        if code != 0 or not (out / "part.npz").is_file():
            size = os.stat(path).st_size
            why = (f"reading it took more than {cpu_budget_s(size)} s of CPU time (far more than its size needs: "
                   "a pickle that describes more than it holds, such as a list that holds itself many times "
                   "over?)" if code in (-24, -9) else
                   f"the reader stopped ({_last_line(stderr) or f'exit status {code}'})")
            raise PartError(f"{path}: not a readable roadrunner log pickle: {why}")
        with np.load(out / "part.npz", allow_pickle=False) as arrays:
            result = {k: arrays[k] for k in arrays.files}
        result["motors"] = json.loads((out / "motors.json").read_text(encoding="utf-8"))
    return result


def _last_line(stderr: bytes) -> str:
    lines = stderr.decode("utf-8", "replace").strip().splitlines()
    return lines[-1][:200] if lines else ""


if __name__ == "__main__":
    sys.exit(_child(sys.argv))
