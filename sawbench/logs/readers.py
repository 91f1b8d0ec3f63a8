"""Reading motor logs from CSV and Parquet files (and, re-exported, roadrunner's Digit logs).

Both tabular readers go through pyarrow, read only the columns the log format uses, and
convert whole columns at once, so a 10-minute 1 kHz log of 20 motors loads in one to two
seconds (benchmarks/bench_log_ingest.py). Every problem with the file is a :class:`~sawbench.errors.ValidationError`
naming the file, the column and the line or row.
"""
from __future__ import annotations

import csv
import gzip
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ..inputs import check_regular
from ..errors import ValidationError
from .formats import DEFAULT_LOG_FORMAT, LogFormat
from .motorlog import STAND, WALK, MotorLog, close_matches
from .roadrunner import read_roadrunner_log

__all__ = ["log_kind", "read_motor_log", "read_roadrunner_log"]

CSV_SUFFIXES = (".csv", ".csv.gz", ".tsv")
PARQUET_SUFFIXES = (".parquet", ".pq")


def log_kind(path: str | Path) -> str:
    """``csv``, ``parquet`` or ``roadrunner`` from the path's suffix (a folder is roadrunner)."""
    p = Path(path)
    name = p.name.lower()
    if p.is_dir() or name.endswith(".pkl"):
        return "roadrunner"
    if name.endswith(CSV_SUFFIXES):
        return "csv"
    if name.endswith(PARQUET_SUFFIXES):
        return "parquet"
    raise ValidationError(
        f"{p}: unknown log type {''.join(p.suffixes) or '(no suffix)'!r}; expected a .csv, .csv.gz, .tsv, "
        ".parquet or .pq file, a roadrunner logdata_part<k>.pkl file or its folder, a ROS .bag, a rosbag2 "
        ".db3 or .mcap file or its folder")


@dataclass
class _Plan:
    """Which file columns feed which canonical channels."""

    time: str
    motors: list[str]
    torque: list[str] | None
    velocity: list[str] | None
    power: list[str] | None
    command: str | None

    def numeric_columns(self) -> list[str]:
        cols = [self.time]
        for group in (self.torque, self.velocity, self.power):
            cols += group or []
        return cols


def _missing(source: str, expected: list[str], have: list[str], what: str) -> ValidationError:
    problems = [f"{c}: not in the file{close_matches(c, have)}" for c in expected]
    shown = ", ".join(have[:10]) + (", ..." if len(have) > 10 else "")
    return ValidationError(f"{source}: missing {what} column(s) {', '.join(expected)}; "
                           f"the file has {len(have)} column(s): {shown}", problems)


def _plan_columns(source: str, have: list[str], fmt: LogFormat) -> _Plan:
    dupes = sorted({c for c in have if have.count(c) > 1})
    if dupes:
        raise ValidationError(f"{source}: duplicate column name(s) {', '.join(dupes)}; each column must be unique")
    if fmt.time.column not in have:
        raise _missing(source, [fmt.time.column], have, "time")
    use_power = fmt.work_from == "power"
    if fmt.motors is not None:
        motors = list(fmt.motors)
        torque = None if use_power else [fmt.motors[m].torque for m in motors]
        velocity = None if use_power else [fmt.motors[m].velocity for m in motors]
        power = [fmt.motors[m].power for m in motors] if use_power else None
    else:
        lead = fmt.power if use_power else fmt.torque
        specs = [fmt.power] if use_power else [fmt.torque, fmt.velocity]
        # A motor is any name one of its channel patterns matches, so a lone velocity
        # column reports its missing torque instead of silently dropping the motor.
        reserved = {fmt.time.column, fmt.command.column if fmt.command else None}
        motors = list(dict.fromkeys(m for c in have if c not in reserved
                                    for spec in specs if (m := spec.match(c)) is not None))
        if not motors:
            raise ValidationError(
                f"{source}: no {'power' if use_power else 'torque'} column matches the pattern {lead.pattern!r} "
                f"(the default layout is time_s, <motor>.torque_nm, <motor>.velocity_rad_s; describe other "
                f"layouts with a log-format YAML, see docs/logs.md); the file has: {', '.join(have[:10])}"
                + (", ..." if len(have) > 10 else ""))
        torque = None if use_power else [fmt.torque.column_for(m) for m in motors]
        velocity = None if use_power else [fmt.velocity.column_for(m) for m in motors]
        power = [fmt.power.column_for(m) for m in motors] if use_power else None
    needed = [c for group in (torque, velocity, power) for c in (group or [])]
    absent = [c for c in needed if c not in have]
    if absent:
        raise _missing(source, absent, have, "motor")
    command = None
    if fmt.command is not None:
        if fmt.command.column in have:
            command = fmt.command.column
        elif fmt.command.required:
            raise _missing(source, [fmt.command.column], have, "command")
    return _Plan(fmt.time.column, motors, torque, velocity, power, command)


def _csv_delimiter(path: Path) -> str:
    return "\t" if path.name.lower().endswith(".tsv") else ","


#: Longest header line of a CSV log read (a line of column names; a file without line breaks is not a log).
MAX_HEADER_CHARS = 1 << 20


def _csv_header(path: Path) -> list[str]:
    opener = gzip.open if path.name.lower().endswith(".gz") else open
    try:
        with opener(path, "rt", encoding="utf-8", newline="") as fh:
            line = fh.readline(MAX_HEADER_CHARS + 1)
        if len(line) > MAX_HEADER_CHARS:
            raise ValidationError(f"{path}: the first line is longer than {MAX_HEADER_CHARS:,} characters; expected "
                                  "a header line with column names")
        row = next(csv.reader([line], delimiter=_csv_delimiter(path)), None)
    except FileNotFoundError:
        raise ValidationError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, csv.Error, EOFError) as exc:
        raise ValidationError(f"{path}: cannot read the header line: {exc}") from None
    if not row:
        raise ValidationError(f"{path}: empty file (expected a header line with column names)")
    return row


def _find_bad_cell(path: Path, columns: list[str]) -> str:
    """Describe the first non-numeric cell of ``columns`` (slow path, only after a failure)."""
    import pyarrow.csv as pacsv

    try:
        table = pacsv.read_csv(path, parse_options=pacsv.ParseOptions(delimiter=_csv_delimiter(path)),
                               convert_options=pacsv.ConvertOptions(
                                   include_columns=columns, column_types={c: pa.string() for c in columns}))
    except pa.ArrowException as exc:
        return f"cannot parse the file: {exc}"
    import pandas as pd

    for col in columns:
        text = table.column(col).to_pandas()
        stripped = text.fillna("").str.strip()
        numbers = pd.to_numeric(stripped.where(stripped != "", "nan"), errors="coerce")
        bad = numbers.isna() & ~stripped.str.lower().isin(["", "nan", "na", "null", "n/a", "-nan"])
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            return f"column {col!r}: non-numeric value {text.iloc[row]!r} at line {row + 2}"
    return "a value could not be read as a number"


def _read_csv_table(path: Path, plan: _Plan) -> pa.Table:
    import pyarrow.csv as pacsv

    numeric = plan.numeric_columns()
    types = {c: pa.float64() for c in numeric}
    include = numeric + ([plan.command] if plan.command else [])
    if plan.command:
        types[plan.command] = pa.string()
    try:
        return pacsv.read_csv(path, parse_options=pacsv.ParseOptions(delimiter=_csv_delimiter(path)),
                              convert_options=pacsv.ConvertOptions(include_columns=include, column_types=types))
    except pa.ArrowInvalid as exc:
        if "conversion error" in str(exc):
            raise ValidationError(f"{path}: {_find_bad_cell(path, numeric)}") from None
        raise ValidationError(f"{path}: cannot parse as CSV: {exc}") from None
    except (pa.ArrowException, OSError) as exc:
        raise ValidationError(f"{path}: cannot read: {exc}") from None


def _read_parquet_table(path: Path, fmt: LogFormat) -> tuple[pa.Table, _Plan]:
    import pyarrow.parquet as pq

    try:
        schema = pq.read_schema(path)
    except FileNotFoundError:
        raise ValidationError(f"{path}: no such file") from None
    except (pa.ArrowException, OSError) as exc:
        raise ValidationError(f"{path}: not a readable Parquet file: {exc}") from None
    plan = _plan_columns(str(path), list(schema.names), fmt)
    for col in plan.numeric_columns():
        typ = schema.field(col).type
        if not (pa.types.is_integer(typ) or pa.types.is_floating(typ) or pa.types.is_decimal(typ)):
            hint = "; store the time as seconds in a float column" if pa.types.is_temporal(typ) else ""
            raise ValidationError(f"{path}: column {col!r} has type {typ}; expected numbers{hint}")
    try:
        table = pq.read_table(path, columns=plan.numeric_columns() + ([plan.command] if plan.command else []))
    except (pa.ArrowException, OSError) as exc:
        raise ValidationError(f"{path}: cannot read: {exc}") from None
    return table, plan


def _column(table: pa.Table, name: str, scale: float) -> np.ndarray:
    col = pc.fill_null(table.column(name).cast(pa.float64()), float("nan"))
    arr = col.to_numpy()
    return arr * scale if scale != 1.0 else np.array(arr, dtype=float)


def _matrix(table: pa.Table, names: list[str] | None, scale: float) -> np.ndarray | None:
    if names is None:
        return None
    # Column-major: each column is written contiguously (row-major writes were 3x slower).
    out = np.empty((table.num_rows, len(names)), dtype=float, order="F")
    for j, name in enumerate(names):
        out[:, j] = _column(table, name, 1.0)
    if scale != 1.0:
        out *= scale
    return out


def _command_labels(source: str, table: pa.Table, plan: _Plan, fmt: LogFormat, locate) -> np.ndarray:
    col = table.column(plan.command)
    if not pa.types.is_string(col.type) and not pa.types.is_large_string(col.type):
        try:
            col = col.cast(pa.string())
        except pa.ArrowException:
            raise ValidationError(f"{source}: command column {plan.command!r} has type {col.type}; "
                                  "expected text such as walk/stand") from None
    col = pc.utf8_trim_whitespace(col)
    encoded = col.combine_chunks().dictionary_encode()
    values = encoded.dictionary.to_pylist()
    indices = encoded.indices.to_numpy(zero_copy_only=False)
    walk, stand = set(fmt.command.walk), set(fmt.command.stand)
    # Per distinct value: 1 = walk, 0 = stand, -1 = not a known command.
    code = np.array([1 if v in walk else 0 if v in stand else -1 for v in values] + [-1], dtype=np.int8)
    idx = np.where(encoded.indices.is_null().to_numpy(zero_copy_only=False), len(values), indices)
    per_row = code[idx.astype(np.int64)]
    if (per_row < 0).any():
        row = int(np.flatnonzero(per_row < 0)[0])
        value = None if idx[row] == len(values) else values[idx[row]]
        raise ValidationError(
            f"{source}: command column {plan.command!r}: unknown value {value!r} at {locate(row)}; expected "
            f"one of walk = {sorted(walk)} or stand = {sorted(stand)} (set command.walk/stand in the log format)")
    return np.where(per_row == 1, WALK, STAND)


def read_motor_log(path: str | Path, fmt: LogFormat | None = None) -> MotorLog:
    """Read a CSV (.csv, .csv.gz, .tsv) or Parquet (.parquet, .pq) motor log.

    ``fmt`` describes the layout (default: ``time_s``, ``<motor>.torque_nm``,
    ``<motor>.velocity_rad_s``, optional ``command``). Values are converted to SI.
    Raises :class:`ValidationError` for a missing file or column, a non-numeric cell, or
    time that is not strictly increasing. NaN values are kept and reported by the
    energy computation only where they are used (see :meth:`MotorLog.check_finite`).
    """
    path = Path(path)
    fmt = fmt or DEFAULT_LOG_FORMAT
    kind = log_kind(path)
    if kind == "roadrunner":
        raise ValidationError(f"{path}: a roadrunner log; read it with read_roadrunner_log")
    check_regular(path)
    if kind == "csv":
        plan = _plan_columns(str(path), _csv_header(path), fmt)
        table = _read_csv_table(path, plan)

        def locate(row: int) -> str:
            return f"line {row + 2}"
    else:
        table, plan = _read_parquet_table(path, fmt)

        def locate(row: int) -> str:
            return f"row {row}"
    source = str(path)
    time_s = _column(table, plan.time, fmt.time.scale_to_s)
    columns = {"time_s": plan.time}
    for kind_name, names in (("torque_nm", plan.torque), ("velocity_rad_s", plan.velocity), ("power_w", plan.power)):
        for motor, col in zip(plan.motors, names or []):
            columns[f"{motor}.{kind_name}"] = col
    command = None
    if plan.command:
        columns["command"] = plan.command
        command = _command_labels(source, table, plan, fmt, locate)
    return MotorLog(
        time_s=time_s,
        torque_nm=_matrix(table, plan.torque, fmt.torque.scale_to_si),
        velocity_rad_s=_matrix(table, plan.velocity, fmt.velocity.scale_to_si),
        power_w=_matrix(table, plan.power, fmt.power.scale_to_si),
        motor_names=plan.motors, command=command, source=source, files=[path], columns=columns, locate=locate)
