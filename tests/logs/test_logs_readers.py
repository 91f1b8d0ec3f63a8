"""CSV / Parquet reading, the log-format YAML, the walking window, and each error's message."""
from __future__ import annotations

import hashlib
import math

import numpy as np
import pandas as pd
import pytest
from logs.logfixtures import default_frame

from sawbench.errors import ValidationError
from sawbench.logs import (
    LogFormat,
    compute_energy,
    load_log_format,
    parse_window,
    per_joint_work,
    read_motor_log,
)


def write(df: pd.DataFrame, path):
    if str(path).endswith(".csv"):
        df.to_csv(path, index=False)
    else:
        df.to_parquet(path, index=False)
    return path


def direct_work(df: pd.DataFrame, motors, window, definition="positive_per_joint") -> float:
    t = df["time_s"].to_numpy()
    tau = df[[f"{m}.torque_nm" for m in motors]].to_numpy()
    qd = df[[f"{m}.velocity_rad_s" for m in motors]].to_numpy()
    return float(per_joint_work(t, tau, qd, definition, window).sum())


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_default_layout_is_read_in_si(tmp_path, suffix):
    df = default_frame()
    log = read_motor_log(write(df, tmp_path / f"walk{suffix}"))
    assert log.motor_names == ["hip", "knee"]
    np.testing.assert_array_equal(log.time_s, df["time_s"].to_numpy())
    np.testing.assert_array_equal(log.torque_nm[:, 1], df["knee.torque_nm"].to_numpy())
    np.testing.assert_array_equal(log.velocity_rad_s[:, 0], df["hip.velocity_rad_s"].to_numpy())
    assert list(log.command[:3]) == ["stand"] * 3 and log.command[60] == "walk"


def test_csv_and_parquet_give_identical_energy(tmp_path):
    df = default_frame(n=2001, motors=("a", "b", "c"))
    r_csv = compute_energy(write(df, tmp_path / "w.csv"))
    r_pq = compute_energy(write(df, tmp_path / "w.parquet"))
    assert r_csv.work_j == r_pq.work_j
    assert r_csv.per_motor_j == r_pq.per_motor_j
    assert r_csv.window_s == r_pq.window_s == (0.5, 1.5)
    assert r_csv.n_samples == r_pq.n_samples == 101
    assert r_csv.work_j == pytest.approx(direct_work(df, ["a", "b", "c"], (0.5, 1.5)), rel=1e-14)


def test_energy_result_fields(tmp_path):
    df = default_frame()
    path = write(df, tmp_path / "w.csv")
    r = compute_energy(path, window_s=(0.25, 1.75), definition="net")
    assert r.definition == "net" and r.window_from == "given" and r.window_s == (0.25, 1.75)
    assert r.log_sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert r.work_j == pytest.approx(direct_work(df, ["hip", "knee"], (0.25, 1.75), "net"), rel=1e-14)
    assert r.duration_s == pytest.approx(1.5) and r.mean_power_w == pytest.approx(r.work_j / 1.5)
    assert r.record_fields() == {"positive_work_j": r.work_j, "work_definition": "net",
                                 "log_sha256": r.log_sha256, "window_s": [0.25, 1.75]}


def test_walking_window_holds_the_command_until_the_next_sample(tmp_path):
    # walk on samples at 0.50 … 1.49 s; the first stand sample after it is at 1.50 s.
    log = read_motor_log(write(default_frame(), tmp_path / "w.csv"))
    assert log.walking_window() == (0.5, 1.5)
    # A walk that lasts to the end of the log ends at the last sample.
    log = read_motor_log(write(default_frame(walk_s=(1.0, 99.0)), tmp_path / "w2.csv"))
    assert log.walking_window() == (1.0, 2.0)


def test_irregular_sampling_via_file(tmp_path):
    rng = np.random.default_rng(4)
    # Jittered clock: every step differs (0.1 to 1.9 × 50 µs), no step is a gap.
    t = np.concatenate(([0.0], np.cumsum(rng.uniform(0.1, 1.9, 40_000) * 5e-5)))
    t *= 2.0 / t[-1]
    w = 2 * math.pi  # one period per second; τ = 3 sin, q̇ = 2 sin(· + 0.6): closed form as in test_logs_work
    df = pd.DataFrame({"time_s": t, "m.torque_nm": 3 * np.sin(w * t), "m.velocity_rad_s": 2 * np.sin(w * t + 0.6)})
    r = compute_energy(write(df, tmp_path / "w.parquet"), window_s=(0.0, 2.0))
    phi = 0.6
    expected = 2 * (3 * 2 / w) * ((math.pi - phi) * math.cos(phi) + math.sin(phi))
    assert r.work_j == pytest.approx(expected, rel=1e-6)


def test_yaml_format_with_units_and_command_values(tmp_path):
    df = default_frame()
    other = pd.DataFrame({
        "t_ms": df["time_s"] * 1000.0,
        "tau_hip": df["hip.torque_nm"] * 1000.0, "dq_hip": np.degrees(df["hip.velocity_rad_s"]),
        "tau_knee": df["knee.torque_nm"] * 1000.0, "dq_knee": np.degrees(df["knee.velocity_rad_s"]),
        "mode": np.where(df["command"] == "walk", 1, 0),
    })
    fmt_path = tmp_path / "fmt.yaml"
    fmt_path.write_text(
        "schema_version: 1\n"
        "time: {column: t_ms, unit: ms}\n"
        "torque: {pattern: 'tau_{motor}', unit: mN*m}\n"
        "velocity: {pattern: 'dq_{motor}', unit: deg/s}\n"
        "command: {column: mode, walk: ['1'], stand: ['0']}\n")
    ref = compute_energy(write(df, tmp_path / "ref.csv"))
    for suffix in (".csv", ".parquet"):
        got = compute_energy(write(other, tmp_path / f"other{suffix}"), fmt=fmt_path)
        assert got.motors == ["hip", "knee"]
        assert got.window_s == pytest.approx(ref.window_s, abs=1e-12)
        assert got.work_j == pytest.approx(ref.work_j, rel=1e-12)


def test_rpm_unit_and_explicit_motor_map(tmp_path):
    df = default_frame(walk_s=None)
    other = pd.DataFrame({"time_s": df["time_s"], "T1": df["knee.torque_nm"],
                          "V1": df["knee.velocity_rad_s"] * 60 / (2 * math.pi)})
    fmt = LogFormat.model_validate({"velocity": {"unit": "rpm"},
                                    "motors": {"knee": {"torque": "T1", "velocity": "V1"}}})
    got = compute_energy(write(other, tmp_path / "o.csv"), window_s=(0.0, 2.0), fmt=fmt)
    assert got.motors == ["knee"]
    assert got.work_j == pytest.approx(direct_work(df, ["knee"], (0.0, 2.0)), rel=1e-12)


def test_power_columns_alternative(tmp_path):
    df = default_frame(walk_s=None)
    power = pd.DataFrame({"time_s": df["time_s"], **{
        f"{m}.power_w": df[f"{m}.torque_nm"] * df[f"{m}.velocity_rad_s"] for m in ("hip", "knee")}})
    got = compute_energy(write(power, tmp_path / "p.parquet"), window_s=(0.1, 1.9),
                         fmt=LogFormat(work_from="power"))
    assert got.work_j == pytest.approx(direct_work(df, ["hip", "knee"], (0.1, 1.9)), rel=1e-12)


def test_required_channels_and_motor_selection(tmp_path):
    path = write(default_frame(), tmp_path / "w.csv")
    ok = compute_energy(path, required_channels=["time_s", "*.torque_nm", "*.velocity_rad_s"])
    knee = compute_energy(path, motors=["knee"])
    assert knee.per_motor_j["knee"] == ok.per_motor_j["knee"] and knee.motors == ["knee"]
    with pytest.raises(ValidationError) as err:
        compute_energy(path, required_channels=["*.power_w", "ankle.torque_nm"])
    msg = str(err.value)
    assert "missing required channel(s): *.power_w, ankle.torque_nm" in msg
    assert "the log has 6 channel(s): time_s, hip.torque_nm" in msg
    with pytest.raises(ValidationError, match=r"(?s)unknown motor\(s\) kne; .*kne: not in the log \(close: knee\)"):
        compute_energy(path, motors=["kne"])


def test_nan_outside_the_window_is_ignored_but_inside_is_an_error(tmp_path):
    df = default_frame()
    df.loc[10, "hip.torque_nm"] = np.nan  # t = 0.10 s, outside the walk (0.5 - 1.5 s)
    path = write(df, tmp_path / "w.csv")
    assert math.isfinite(compute_energy(path).work_j)
    df.loc[80, "knee.velocity_rad_s"] = np.nan  # t = 0.80 s, inside
    path = write(df, tmp_path / "w.csv")
    with pytest.raises(ValidationError) as err:
        compute_energy(path)
    msg = str(err.value)
    assert "missing or non-finite values in 1 used column(s)" in msg
    assert "column 'knee.velocity_rad_s': nan at line 82 (t = 0.8 s)" in msg


def test_time_going_backwards_names_the_lines(tmp_path):
    df = default_frame()
    df.loc[50, "time_s"] = 0.2
    with pytest.raises(ValidationError) as err:
        read_motor_log(write(df, tmp_path / "w.csv"))
    msg = str(err.value)
    assert "column 'time_s': time is not strictly increasing at 1 row(s)" in msg
    assert "line 52: 0.2 s after 0.49 s" in msg
    df.loc[50, "time_s"] = 0.49  # repeated timestamp; Parquet rows count from 0
    with pytest.raises(ValidationError, match="row 50: 0.49 s after 0.49 s"):
        read_motor_log(write(df, tmp_path / "w.parquet"))


def test_gap_is_reported_with_its_place(tmp_path):
    df = default_frame(n=401)
    df = df[(df["time_s"] < 0.9) | (df["time_s"] > 1.1)]  # 0.2 s hole = 20 × the 10 ms step
    path = write(df, tmp_path / "w.csv")
    with pytest.raises(ValidationError) as err:
        compute_energy(path, window_s=(0.5, 1.5))
    msg = str(err.value)
    assert "1 gap(s) longer than 10 × the median step (0.01 s)" in msg
    assert "0.22 s between line 91 (t = 0.89 s) and t = 1.11 s" in msg
    # Configurable: a larger factor accepts it; a window that avoids the gap is fine.
    assert compute_energy(path, window_s=(0.5, 1.5), max_gap_factor=30).n_samples > 0
    assert compute_energy(path, window_s=(1.2, 3.0)).n_samples == 181


def test_missing_channel_lists_expected_and_close_matches(tmp_path):
    df = default_frame().rename(columns={"knee.velocity_rad_s": "knee.velocity_rads"})
    with pytest.raises(ValidationError) as err:
        read_motor_log(write(df, tmp_path / "w.csv"))
    msg = str(err.value)
    assert "missing motor column(s) knee.velocity_rad_s; the file has 6 column(s)" in msg
    assert "knee.velocity_rad_s: not in the file (close: knee.velocity_rads" in msg
    # A lone velocity column is not silently dropped: its torque is reported missing.
    df = default_frame().drop(columns=["hip.torque_nm"])
    with pytest.raises(ValidationError, match=r"missing motor column\(s\) hip.torque_nm"):
        read_motor_log(write(df, tmp_path / "w.parquet"))
    with pytest.raises(ValidationError, match=r"missing time column\(s\) time_s"):
        read_motor_log(write(default_frame().drop(columns=["time_s"]), tmp_path / "w.csv"))
    with pytest.raises(ValidationError, match="no torque column matches the pattern"):
        read_motor_log(write(pd.DataFrame({"time_s": [0.0, 1.0], "x": [1, 2]}), tmp_path / "w.csv"))


def test_window_errors(tmp_path):
    path = write(default_frame(), tmp_path / "w.csv")
    with pytest.raises(ValidationError, match=r"window \[1.5, 3\] s \(as given\) lies outside the log's time span "
                                              r"\[0, 2\] s"):
        compute_energy(path, window_s=(1.5, 3.0))
    with pytest.raises(ValidationError, match="empty window: end 1 s is not after start 1 s"):
        compute_energy(path, window_s=(1.0, 1.0))
    with pytest.raises(ValidationError, match=r"empty window: no log sample lies in \[1.001, 1.009\] s"):
        compute_energy(path, window_s=(1.001, 1.009))


def test_walking_window_errors(tmp_path):
    df = default_frame(walk_s=None)
    with pytest.raises(ValidationError, match=r"no command channel .*\(--window START:END in seconds\)"):
        compute_energy(write(df, tmp_path / "a.csv"))
    df["command"] = "stand"
    with pytest.raises(ValidationError, match="never says 'walk'"):
        compute_energy(write(df, tmp_path / "b.csv"))
    t = df["time_s"]
    df["command"] = np.where(((t >= 0.2) & (t < 0.4)) | ((t >= 1.0) & (t < 1.3)), "walk", "stand")
    with pytest.raises(ValidationError) as err:
        compute_energy(write(df, tmp_path / "c.csv"))
    msg = str(err.value)
    assert "ambiguous walking window: the command channel has 2 separate walks ([0.2, 0.4] s, [1, 1.3] s)" in msg
    assert "--window" in msg
    # An explicit window overrides an ambiguous command column.
    assert compute_energy(write(df, tmp_path / "c.csv"), window_s=(1.0, 1.3)).window_from == "given"


def test_unknown_command_value(tmp_path):
    df = default_frame()
    df.loc[7, "command"] = "run"
    with pytest.raises(ValidationError, match=r"command column 'command': unknown value 'run' at line 9; "
                                              r"expected one of walk = \['walk'\] or stand = \['stand'\]"):
        read_motor_log(write(df, tmp_path / "w.csv"))


def test_non_numeric_cell_names_column_line_and_value(tmp_path):
    path = tmp_path / "w.csv"
    write(default_frame(), path)
    lines = path.read_text().splitlines()
    cells = lines[30].split(",")
    cells[2] = "12.3.4"  # hip.velocity_rad_s
    lines[30] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValidationError, match=r"column 'hip.velocity_rad_s': non-numeric value '12.3.4' at line 31"):
        read_motor_log(path)


def test_parquet_text_column_is_rejected(tmp_path):
    df = default_frame()
    df["hip.torque_nm"] = df["hip.torque_nm"].astype(str)
    with pytest.raises(ValidationError, match="column 'hip.torque_nm' has type (large_)?string; expected numbers"):
        read_motor_log(write(df, tmp_path / "w.parquet"))


def test_file_level_errors(tmp_path):
    with pytest.raises(ValidationError, match="unknown log type '.txt'"):
        compute_energy(tmp_path / "w.txt")
    with pytest.raises(ValidationError, match="no such file"):
        compute_energy(tmp_path / "absent.csv")
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(ValidationError, match="empty file"):
        compute_energy(tmp_path / "empty.csv")
    (tmp_path / "junk.parquet").write_bytes(b"not parquet at all")
    with pytest.raises(ValidationError, match="not a readable Parquet file"):
        compute_energy(tmp_path / "junk.parquet")
    (tmp_path / "one.csv").write_text("time_s,a.torque_nm,a.velocity_rad_s\n0,1,1\n")
    with pytest.raises(ValidationError, match="needs at least 2 samples, found 1"):
        compute_energy(tmp_path / "one.csv", window_s=(0, 1))


def test_log_format_yaml_errors_name_the_line(tmp_path):
    p = tmp_path / "fmt.yaml"
    p.write_text("time: {column: t, unit: ms}\ntorque:\n  pattern: tau\n  unit: Nm\nvelocty: {}\n")
    with pytest.raises(ValidationError) as err:
        load_log_format(p)
    msg = str(err.value)
    assert "invalid log format (3 problem(s))" in msg
    assert f"{p}:3: torque.pattern: must contain {{motor}} exactly once, got 'tau'" in msg
    assert f"{p}:4: torque.unit: Input should be 'N*m' or 'mN*m'" in msg
    assert f"{p}:5: velocty: unknown field" in msg
    p.write_text("work_from: power\nmotors: {knee: {torque: T}}\n")
    with pytest.raises(ValidationError, match="motors.knee: work_from is 'power' but no power column is given"):
        load_log_format(p)
    p.write_text("command: {walk: [go], stand: [go]}\n")
    with pytest.raises(ValidationError, match=r"values \['go'\] are listed under both walk and stand"):
        load_log_format(p)


def test_parse_window():
    assert parse_window("12.5,22.5") == (12.5, 22.5)
    assert parse_window(" 1 : 2 ") == (1.0, 2.0)
    for bad, message in (("12.5", "expected START:END"), ("a,b", "expected START:END"),
                         ("3,1", "END must be after START"), ("nan,1", "finite")):
        with pytest.raises(ValidationError, match=message):
            parse_window(bad)


def test_gzip_csv_and_tsv_read_like_csv(tmp_path):
    df = default_frame()
    ref = compute_energy(write(df, tmp_path / "w.csv"))
    df.to_csv(tmp_path / "w.csv.gz", index=False)
    df.to_csv(tmp_path / "w.tsv", index=False, sep="\t")
    assert compute_energy(tmp_path / "w.csv.gz").work_j == ref.work_j
    assert compute_energy(tmp_path / "w.tsv").work_j == ref.work_j
