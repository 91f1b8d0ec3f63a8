"""roadrunner Digit hardware logs: synthetic logdata_part<k>.pkl files built per the interface doc §7."""
from __future__ import annotations

import hashlib
import math
import pickle

import numpy as np
import pytest
from logs.logfixtures import LLAPI_MOTORS, roadrunner_parts

from sawbench.errors import ValidationError
from sawbench.logs import compute_energy, integrate_work, read_log, read_roadrunner_log


def test_parts_are_concatenated_in_order_with_llapi_names(tmp_path):
    expected = roadrunner_parts(tmp_path / "run")
    log = read_roadrunner_log(tmp_path / "run")
    assert log.motor_names == LLAPI_MOTORS and len(log.motor_names) == 20
    np.testing.assert_array_equal(log.time_s, expected["time"])
    np.testing.assert_array_equal(log.torque_nm, expected["torque"])
    np.testing.assert_array_equal(log.velocity_rad_s, expected["velocity"])
    np.testing.assert_allclose(log.power_w, expected["torque"] * expected["velocity"], rtol=1e-15)
    assert log.n_samples == 7000  # 1.5 s + 2.0 s at 2 kHz
    assert [f.name for f in log.files] == ["logdata_part0.pkl", "logdata_part1.pkl"]
    assert log.locate(3001) == "logdata_part1.pkl llapi sample 1"


def test_walking_window_from_the_policy_rate_commands(tmp_path):
    expected = roadrunner_parts(tmp_path / "run", walk_s=(1.0, 3.0))
    log = read_roadrunner_log(tmp_path / "run")
    # The walk spans the part boundary at 101.5 s; its ends are policy steps, which are
    # LLAPI sample times here.
    start, end = log.walking_window()
    assert start == pytest.approx(expected["walk_s"][0], abs=1e-12)
    assert end == pytest.approx(expected["walk_s"][1], abs=1e-12)


def test_energy_equals_direct_integration_and_closed_form(tmp_path):
    expected = roadrunner_parts(tmp_path / "run", walk_s=(1.0, 3.0))
    r = compute_energy(tmp_path / "run")
    assert r.window_from == "command"
    direct = integrate_work(expected["time"], expected["torque"], expected["velocity"],
                            window_s=r.window_s)
    assert r.work_j == pytest.approx(direct, rel=1e-13)
    # Closed form (derived in test_logs_work.closed_form): each motor has τ = 10 sin(ωt + j),
    # q̇ = 3 sin(ωt + j + 0.5) at 1.2 Hz, so over any two whole periods its positive work is
    # 2 · AB/ω [(π − φ) cos φ + sin φ] with φ = 0.5, whatever the start.
    w = 2 * math.pi * 1.2
    t0 = 101.25
    window = (t0, t0 + 2 / 1.2)
    r2 = compute_energy(tmp_path / "run", window_s=window)
    phi = 0.5
    per_motor = 2 * (10 * 3 / w) * ((math.pi - phi) * math.cos(phi) + math.sin(phi))
    assert r2.work_j == pytest.approx(20 * per_motor, rel=1e-6)
    whole = b"".join((tmp_path / "run" / f"logdata_part{k}.pkl").read_bytes() for k in (0, 1))
    assert r.log_sha256 == hashlib.sha256(whole).hexdigest()


def test_single_part_file_numpy_values_and_nested_keys(tmp_path):
    expected = roadrunner_parts(tmp_path / "run", seconds_per_part=(4.0,), numpy_values=True, nested=True)
    log = read_log(tmp_path / "run" / "logdata_part0.pkl")
    np.testing.assert_array_equal(log.torque_nm, expected["torque"])
    assert log.walking_window() == pytest.approx(expected["walk_s"], abs=1e-12)


def test_no_walk_command_means_no_window(tmp_path):
    roadrunner_parts(tmp_path / "run", vx=0.0)
    with pytest.raises(ValidationError, match=r"never says 'walk'; give the walking window explicitly \(--window"):
        compute_energy(tmp_path / "run")


def test_missing_part_is_an_error(tmp_path):
    roadrunner_parts(tmp_path / "run", seconds_per_part=(0.5, 0.5, 0.5))
    (tmp_path / "run" / "logdata_part1.pkl").unlink()
    with pytest.raises(ValidationError, match=r"not consecutive: missing logdata_part1.pkl \(found parts 0, 2\)"):
        read_roadrunner_log(tmp_path / "run")


def test_folder_without_parts(tmp_path):
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(ValidationError, match="no logdata_part<k>.pkl files in this folder; it holds: notes.txt"):
        read_roadrunner_log(tmp_path)


def _rewrite(path, change):
    with open(path, "rb") as fh:
        data = pickle.load(fh)
    change(data)
    with open(path, "wb") as fh:
        pickle.dump(data, fh)


def test_time_backwards_across_parts_names_the_part(tmp_path):
    roadrunner_parts(tmp_path / "run")
    part1 = tmp_path / "run" / "logdata_part1.pkl"
    _rewrite(part1, lambda d: d["llapi"].__setitem__("time", [t - 50.0 for t in d["llapi"]["time"]]))
    with pytest.raises(ValidationError, match=r"time is not strictly increasing at 1 row\(s\)(?s:.*)"
                                              r"logdata_part1.pkl llapi sample 0"):
        read_roadrunner_log(tmp_path / "run")


def test_channel_problems(tmp_path):
    roadrunner_parts(tmp_path / "run", seconds_per_part=(0.5,))
    part = tmp_path / "run" / "logdata_part0.pkl"
    _rewrite(part, lambda d: d["llapi"]["motor/torque"]["left-leg/knee"].pop())
    with pytest.raises(ValidationError, match="llapi/motor/torque/left-leg/knee has 999 samples but llapi/time has 1000"):
        read_roadrunner_log(part)
    roadrunner_parts(tmp_path / "run", seconds_per_part=(0.5,))
    _rewrite(part, lambda d: d["llapi"].pop("motor/velocity"))
    with pytest.raises(ValidationError, match="missing channel llapi/motor/velocity"):
        read_roadrunner_log(part)
    roadrunner_parts(tmp_path / "run", seconds_per_part=(0.5,))
    _rewrite(part, lambda d: d["llapi"]["motor/velocity"]["left-leg/knee"].__setitem__(3, "x"))
    with pytest.raises(ValidationError, match="llapi/motor/velocity/left-leg/knee: non-numeric value 'x'"):
        read_roadrunner_log(part)
    roadrunner_parts(tmp_path / "run", seconds_per_part=(0.5,))
    _rewrite(part, lambda d: d["llapi"]["motor/velocity"]["left-leg/knee"].__setitem__(3, float("nan")))
    with pytest.raises(ValidationError, match=r"column 'llapi/motor/velocity/left-leg/knee': nan at "
                                              r"logdata_part0.pkl llapi sample 3"):
        compute_energy(part, window_s=(100.0, 100.4))


def test_pickle_with_other_objects_is_refused(tmp_path):
    import collections

    path = tmp_path / "logdata_part0.pkl"
    with open(path, "wb") as fh:
        pickle.dump({"llapi": collections.OrderedDict(time=[0.0, 1.0])}, fh)
    with pytest.raises(ValidationError, match="refusing to load collections.OrderedDict"):
        read_roadrunner_log(path)
    path.write_bytes(b"\x80\x04garbage")
    with pytest.raises(ValidationError, match="not a readable roadrunner log pickle"):
        read_roadrunner_log(path)
