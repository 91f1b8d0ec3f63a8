"""Logs are read with bounded work: a roadrunner pickle part in a child process with its CPU
time and memory limited, never walked; logs read whole refused over their size limit; bags
and MCAP files refused from their first bytes when they are not what their name says."""
from __future__ import annotations

import pickle

import numpy as np
import pytest

from logs.logfixtures import roadrunner_parts
from sawbench.errors import ValidationError
from sawbench.logs import read_log_data, read_roadrunner_log
from sawbench.logs import limits, pickle_part


def _shared_lists(levels: int = 60) -> list:
    value = [1.0]
    for _ in range(levels):
        value = [value, value]
    return value


def test_a_list_holding_itself_many_times_over_is_refused_at_once(tmp_path):
    bomb = _shared_lists()
    part = tmp_path / "logdata_part0.pkl"
    part.write_bytes(pickle.dumps({"llapi": {"time": bomb, "motor/torque": {"k": bomb}}}, protocol=2))
    assert part.stat().st_size < 2000  # 2^60 numbers in under 2 KB
    with pytest.raises(ValidationError, match=r"llapi/time: non-numeric value \[\[\[\.\.\.\]"):
        read_roadrunner_log(part)


def test_a_key_that_hashes_forever_is_stopped_by_the_cpu_limit(tmp_path, monkeypatch):
    monkeypatch.setattr(pickle_part, "CPU_BASE_S", 1.0)
    part = tmp_path / "logdata_part0.pkl"
    part.write_bytes(b"\x80\x02}" + b")q\x000" + b"h\x00h\x00\x86q\x000" * 60 + b"h\x00K\x01s.")
    with pytest.raises(ValidationError, match=r"took more than \d+ s of CPU time"):
        read_roadrunner_log(part)


def test_an_array_asking_for_gigabytes_is_stopped_by_the_memory_limit(tmp_path):
    class Huge:
        def __reduce__(self):
            return (np._core.multiarray._reconstruct, (np.ndarray, (10 ** 11,), b"b"))

    part = tmp_path / "logdata_part0.pkl"
    part.write_bytes(pickle.dumps({"llapi": {"time": Huge()}}, protocol=2))
    with pytest.raises(ValidationError, match="not a readable roadrunner log pickle"):
        read_roadrunner_log(part)


def test_a_real_log_reads_the_same_through_the_child(tmp_path):
    expected = roadrunner_parts(tmp_path / "run", seconds_per_part=(0.2, 0.3))
    log = read_roadrunner_log(tmp_path / "run")
    assert np.array_equal(log.time_s, expected["time"]) and np.array_equal(log.torque_nm, expected["torque"])


def test_the_child_is_a_fresh_interpreter_when_forking_is_not_safe(tmp_path, monkeypatch):
    monkeypatch.setattr(pickle_part, "_fork_is_safe", lambda: False)
    expected = roadrunner_parts(tmp_path / "run", seconds_per_part=(0.2,))
    assert np.array_equal(read_roadrunner_log(tmp_path / "run").time_s, expected["time"])


def test_a_log_read_whole_is_refused_over_its_size_limit(tmp_path):
    log = tmp_path / "walk.csv"
    log.write_text("time_s,knee.torque_nm,knee.velocity_rad_s\n" + "0.0,1.0,1.0\n" * 200)
    limits.check_whole_log(log)  # 2.4 KB: far within the default limit
    with pytest.raises(ValidationError, match=r"walk.csv: 2,442 bytes is larger than the limit for a log read into memory \(1,000 bytes\)"):
        limits.check_whole_log(log, limit=1000)
    part = tmp_path / "logdata_part0.pkl"
    with open(part, "wb") as fh:
        fh.truncate(limits.MAX_WHOLE_LOG_BYTES + 1)
    with pytest.raises(ValidationError, match="1,024 MiB is larger than the limit"):
        read_roadrunner_log(part)


@pytest.mark.parametrize("name, what", [("walk.bag", "ROS 1 bag"), ("walk.mcap", "MCAP file"),
                                        ("walk.db3", "rosbag2 .db3 file")])
def test_a_sparse_bag_is_refused_from_its_first_bytes(tmp_path, name, what):
    bag = tmp_path / name
    with open(bag, "wb") as fh:
        fh.truncate(2 * 1024 ** 3)  # 2 GB long, nothing on disk
    with pytest.raises(ValidationError, match=f"not a readable {what} .*starts with zeros"):
        read_log_data(bag)


def test_a_csv_log_without_line_breaks_is_refused_after_its_first_mebibyte(tmp_path):
    log = tmp_path / "walk.csv"
    with open(log, "wb") as fh:
        fh.truncate(50 * 1024 ** 2)
    with pytest.raises(ValidationError, match="the first line is longer than 1,048,576 characters"):
        read_log_data(log)
