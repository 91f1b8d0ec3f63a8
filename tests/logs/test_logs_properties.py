"""Property tests of every log parser: bad input gives a ValidationError, never another exception."""
from __future__ import annotations

import math
import pickle
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from logs.logfixtures import roadrunner_parts

from sawbench.errors import SawbenchError, ValidationError
from sawbench.logs import compute_energy, load_log_format, read_roadrunner_log

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])

MOTORS = ("hip", "knee")
COLUMNS = ["time_s"] + [f"{m}.{k}" for m in MOTORS for k in ("torque_nm", "velocity_rad_s")]


def good_frame(n: int) -> pd.DataFrame:
    t = np.arange(n) * 0.01
    data = {"time_s": t}
    for j, m in enumerate(MOTORS):
        data[f"{m}.torque_nm"] = np.round(10 * np.sin(3 * t + j), 6)
        data[f"{m}.velocity_rad_s"] = np.round(np.cos(2 * t + j), 6)
    return pd.DataFrame(data)


def _is_finite_number(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


# Cells that are not a finite number, without CSV-special characters (those are below).
BAD_CELL = st.one_of(
    st.sampled_from(["", "nan", "NaN", "inf", "-inf", "abc", "1.2.3", "--", "1e", "0x1g", "N/A", "null", "1x"]),
    st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters=',"\r\n'),
            min_size=1, max_size=8),
).filter(lambda s: not _is_finite_number(s.strip()) and s.strip() == s)


def write_csv(df: pd.DataFrame, folder: Path, replace: tuple[int, str, str] | None = None) -> Path:
    """The CSV text written by hand so a bad cell goes into the file verbatim."""
    lines = [",".join(df.columns)]
    for i, row in enumerate(df.itertuples(index=False)):
        cells = [repr(float(v)) for v in row]
        if replace is not None and replace[0] == i:
            cells[list(df.columns).index(replace[1])] = replace[2]
        lines.append(",".join(cells))
    path = folder / "log.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


@SETTINGS
@given(n=st.integers(5, 40), data=st.data(), cell=BAD_CELL)
def test_bad_cell_in_csv_is_a_validation_error_naming_the_column(n, data, cell):
    row = data.draw(st.integers(0, n - 1))
    column = data.draw(st.sampled_from(COLUMNS))
    with tempfile.TemporaryDirectory() as tmp:
        path = write_csv(good_frame(n), Path(tmp), (row, column, cell))
        try:
            compute_energy(path, window_s=(0.0, (n - 1) * 0.01))
        except ValidationError as exc:
            assert column in str(exc)
        else:
            raise AssertionError(f"no error for {cell!r} in {column} row {row}")


@SETTINGS
@given(n=st.integers(5, 40), data=st.data(), fmt=st.sampled_from(["csv", "parquet"]),
       bad=st.sampled_from([np.nan, np.inf, -np.inf, None]))
def test_missing_or_infinite_value_in_either_format(n, data, fmt, bad):
    df = good_frame(n).astype(object)
    row = data.draw(st.integers(0, n - 1))
    column = data.draw(st.sampled_from(COLUMNS))
    df.loc[row, column] = bad
    df = df.astype(float)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"log.{fmt}"
        df.to_csv(path, index=False) if fmt == "csv" else df.to_parquet(path, index=False)
        try:
            compute_energy(path, window_s=(0.0, (n - 1) * 0.01))
        except ValidationError as exc:
            assert column in str(exc) and ("non-finite" in str(exc) or "inf" in str(exc))
        else:
            raise AssertionError(f"no error for {bad!r} in {column} row {row}")


@SETTINGS
@given(n=st.integers(3, 40), perm_seed=st.integers(0, 2**32 - 1), fmt=st.sampled_from(["csv", "parquet"]))
def test_shuffled_timestamps_are_rejected(n, perm_seed, fmt):
    df = good_frame(n)
    perm = np.random.default_rng(perm_seed).permutation(n)
    if np.all(perm == np.arange(n)):
        perm = perm[::-1]
    df["time_s"] = df["time_s"].to_numpy()[perm]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"log.{fmt}"
        df.to_csv(path, index=False) if fmt == "csv" else df.to_parquet(path, index=False)
        try:
            compute_energy(path, window_s=(0.0, 0.01))
        except ValidationError as exc:
            assert "time is not strictly increasing" in str(exc)
        else:
            raise AssertionError("shuffled time accepted")


@SETTINGS
@given(drop=st.sets(st.sampled_from(COLUMNS), min_size=1, max_size=len(COLUMNS) - 1), fmt=st.sampled_from(["csv", "parquet"]))
def test_missing_columns_are_rejected(drop, fmt):
    df = good_frame(10).drop(columns=sorted(drop))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"log.{fmt}"
        df.to_csv(path, index=False) if fmt == "csv" else df.to_parquet(path, index=False)
        try:
            # Dropping both columns of a motor leaves a valid one-motor log; the protocol's
            # required channels are what makes every motor mandatory.
            compute_energy(path, window_s=(0.0, 0.05), required_channels=COLUMNS)
        except ValidationError as exc:
            assert "missing" in str(exc) or "no torque column" in str(exc)
        else:
            raise AssertionError(f"accepted a log without {drop}")


@settings(SETTINGS, max_examples=100)
@given(data=st.binary(max_size=300), at=st.integers(0, 2000), mode=st.sampled_from(["insert", "overwrite", "cut"]))
def test_corrupted_csv_bytes_never_raise_anything_else(data, at, mode):
    """Arbitrary byte damage (quotes, commas, newlines, invalid UTF-8): a result or a SawbenchError."""
    with tempfile.TemporaryDirectory() as tmp:
        path = write_csv(good_frame(30), Path(tmp))
        raw = path.read_bytes()
        at = min(at, len(raw))
        raw = {"insert": raw[:at] + data + raw[at:], "overwrite": raw[:at] + data + raw[at + len(data):],
               "cut": raw[:at]}[mode]
        path.write_bytes(raw)
        try:
            compute_energy(path, window_s=(0.0, 0.05))
        except SawbenchError:
            pass


YAML_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=False) | st.text(max_size=12),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=8), children, max_size=3),
    max_leaves=8)
FORMAT_KEYS = ["schema_version", "time", "work_from", "torque", "velocity", "power", "motors", "command",
               "column", "unit", "pattern", "walk", "stand", "scale", "bogus"]


@SETTINGS
@given(doc=st.dictionaries(st.sampled_from(FORMAT_KEYS), YAML_VALUES, max_size=5) | YAML_VALUES)
def test_log_format_yaml_is_valid_or_a_validation_error(doc):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fmt.yaml"
        path.write_text(yaml.safe_dump(doc))
        try:
            load_log_format(path)
        except ValidationError:
            pass


def _damage(data: dict, what: str, rng: np.random.Generator) -> None:
    llapi = data["llapi"]
    motor = rng.choice(list(llapi["motor/torque"]))
    if what == "truncate":
        llapi["motor/velocity"][motor] = llapi["motor/velocity"][motor][:-3]
    elif what == "text":
        llapi["motor/torque"][motor][int(rng.integers(0, 50))] = "oops"
    elif what == "not_a_list":
        llapi["motor/torque"][motor] = 3.0
    elif what == "drop_motor":
        del llapi["motor/velocity"][motor]
    elif what == "drop_llapi":
        del data["llapi"]
    elif what == "time_backwards":
        t = llapi["time"]
        i = int(rng.integers(1, len(t)))
        t[i] = t[i - 1] - 0.001
    elif what == "nested_list":
        llapi["time"] = [[x] for x in llapi["time"]]
    elif what == "not_a_dict":
        data["llapi"] = [1, 2, 3]


@SETTINGS
@given(what=st.sampled_from(["truncate", "text", "not_a_list", "drop_motor", "drop_llapi", "time_backwards",
                             "nested_list", "not_a_dict"]), seed=st.integers(0, 1000))
def test_damaged_roadrunner_pickles_are_validation_errors(what, seed):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "run"
        roadrunner_parts(folder, seconds_per_part=(0.1,))
        part = folder / "logdata_part0.pkl"
        with open(part, "rb") as fh:
            data = pickle.load(fh)
        _damage(data, what, np.random.default_rng(seed))
        with open(part, "wb") as fh:
            pickle.dump(data, fh)
        try:
            read_roadrunner_log(folder)
        except ValidationError:
            pass
        else:
            raise AssertionError(f"damage {what!r} accepted")
