"""check_profile and check_controller, on a tiny model and on every shipped profile/controller."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from paths import SHARED
from sawbench.errors import LookupFailed, NotAvailable, ValidationError
from sawbench.sim.checker import check_controller, check_profile
from sawbench.sim.controller import Command
from sawbench.sim.profile import load_profile, shipped_profiles
from sawbench.sim.registry import iter_shipped_controllers, resolve_controller
from sawbench.sim.robot import SimRobot

sys.path.insert(0, str(Path(__file__).resolve().parent))
import toy_robots as toys  # noqa: E402  (hopper2: the tiny hand-checkable model)

DATA_DIRS = {"SAWBENCH_DIGIT_DIR": SHARED / "third_party" / "roadrunner-digit",
             "SAWBENCH_T1_DIR": SHARED / "third_party" / "booster-t1"}


def write(tmp_path, rope="{site: rope}", actuation="{mode: pd, kp: [50, 60], kd: [2, 3]}", extra=""):
    return toys.write_hopper2(tmp_path, rope=rope, actuation=actuation, extra=extra)


class Hold:
    """Holds the joints at zero (a PD setpoint); optionally misbehaves."""

    rate_hz = 100.0

    def __init__(self, n=2, random=False):
        self.n, self.random = n, random

    def reset(self, model, seed):
        self.rng = np.random.default_rng(None if self.random else seed)

    def act(self, obs, command):
        return self.rng.normal(0, 0.01, self.n) if self.random else np.zeros(self.n)


def test_good_profile_has_no_problems(tmp_path):
    assert check_profile(write(tmp_path)) == []


def test_unknown_body_is_named_with_a_suggestion(tmp_path):
    problems = check_profile(write(tmp_path, rope="{body: bsae, height_m: 0.7}"))
    assert problems == ["rope.body: unknown body 'bsae' (did you mean 'base'?)"]


def test_wrong_actuator_count_and_raise(tmp_path):
    path = write(tmp_path, actuation="{mode: pd, kp: [50, 60, 70], kd: [2, 3]}")
    assert check_profile(path) == ["actuation.kp: 3 values for 2 actuators (wrong actuator count)"]
    with pytest.raises(ValidationError, match="does not fit its model"):
        check_profile(path, raise_on_error=True)


def test_unknown_actuator_and_joint(tmp_path):
    path = write(tmp_path, actuation="{mode: torque, actuators: [lhip, knee]}")
    profile = load_profile(path)
    profile.standing_pose.joint_positions_rad["lknee"] = 0.1
    problems = check_profile(profile)
    assert "actuation.actuators: unknown actuator 'knee'" in problems[0]
    assert any("unknown joint 'lknee'" in p for p in problems)


def test_speed_limit_needs_user_rpm_and_pose_checked(tmp_path):
    path = toys.write_hopper2(tmp_path, actuation="{mode: pd, kp: 1, kd: 1, speed_torque_limit: true}",
                              xml=toys.HOPPER2_XML.replace(' user="600"', ""))
    assert any("speed_torque_limit" in p for p in check_profile(path))
    path = toys.write_hopper2(tmp_path)
    path.write_text(path.read_text().replace("[0, 0, 0.515]", "[0, 0, 0.3]"))
    assert any("already counts as fallen" in p for p in check_profile(path))


class Spy:
    """Wraps a controller and records what the checker does with it."""

    def __init__(self, inner):
        self.inner, self.rate_hz = inner, inner.rate_hz
        self.resets, self.commands, self.times = [], [], []
        self.robot = None

    def reset(self, model, seed):
        self.resets.append(seed)
        self.inner.reset(model, seed)

    def act(self, obs, command):
        self.commands.append(command)
        if self.robot is not None:
            self.times.append(float(self.robot.data.time))
        return self.inner.act(obs, command)


def test_check_controller_runs_a_good_one_twice_from_the_seed(tmp_path):
    robot = SimRobot.from_profile(write(tmp_path))
    spy = Spy(Hold())
    spy.robot = robot
    command = Command(0.3, 0.0, 0.1)
    check_controller(spy, robot, seconds=0.3, seed=11, command=command)   # raises on any problem
    # 0.3 s at 100 Hz = 30 controller steps per run, two runs (determinism), each from reset(seed).
    assert spy.resets == [11, 11]
    assert len(spy.commands) == 60 and set(spy.commands) == {command}
    # 1 kHz physics, 100 Hz controller: 10 physics steps between calls; each run starts at t = 0.
    expected = [k * 0.01 for k in range(30)] * 2
    assert spy.times == pytest.approx(expected, abs=1e-9)


def test_check_controller_notices_a_difference_late_in_the_second_run(tmp_path):
    class LateDrift(Hold):
        calls = 0

        def act(self, obs, command):
            LateDrift.calls += 1
            out = np.zeros(self.n)
            if LateDrift.calls == 30 + 25:      # the 25th step of the second run
                out[1] = 1e-3
            return out

    robot = SimRobot.from_profile(write(tmp_path))
    with pytest.raises(ValidationError) as err:
        check_controller(LateDrift(), robot, seconds=0.3, seed=1)
    assert err.value.problems == ["not deterministic: two runs from a reset with seed 1 differ from call 25 of 30 "
                                  "(t=0.240 s) on, first at actuator 'rhip' (0.0 then 0.001); up to 0.001 "
                                  "over 1 of 30 calls"]


def test_check_controller_refuses_non_finite_targets(tmp_path):
    class NaN(Hold):
        def act(self, obs, command):
            return np.array([0.0, np.nan])

    with pytest.raises(ValidationError) as err:
        check_controller(NaN(), SimRobot.from_profile(write(tmp_path)))
    assert err.value.problems == ["act returned non-finite targets"]


@pytest.mark.parametrize("controller, message", [
    (Hold(random=True), "not deterministic"),
    (Hold(n=3), "shape (3,)"),
])
def test_check_controller_finds_problems(tmp_path, controller, message):
    robot = SimRobot.from_profile(write(tmp_path))
    with pytest.raises(ValidationError) as err:
        check_controller(controller, robot)
    assert message in str(err.value)


def test_check_controller_rate_must_divide_physics_rate(tmp_path):
    robot = SimRobot.from_profile(write(tmp_path))
    bad = Hold()
    bad.rate_hz = 300.0   # 1 kHz physics
    with pytest.raises(ValidationError, match="not a divisor"):
        check_controller(bad, robot)


def test_resolve_controller_by_attr_spec_and_profile_name(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    (tmp_path / "my_ctrl.py").write_text(
        "import numpy as np\n"
        "class Hold:\n"
        "    rate_hz = 50.0\n"
        "    def __init__(self, robot, gain=1.0):\n"
        "        self.n, self.gain = robot.n_actuators, gain\n"
        "    def reset(self, model, seed): pass\n"
        "    def act(self, obs, command): return np.full(self.n, self.gain * command.vx_m_s)\n")
    (tmp_path / "spec.yaml").write_text("kind: python\nfactory: my_ctrl:Hold\nkwargs: {gain: 2.0}\n")
    path = write(tmp_path, extra="controllers: {hold: spec.yaml, raw: 'my_ctrl:Hold'}\ndefault_controller: hold\n")
    robot = SimRobot.from_profile(path)
    obs = robot.observation()
    assert resolve_controller("my_ctrl:Hold", robot).act(obs, Command(1.0)).tolist() == [1.0, 1.0]
    assert resolve_controller(tmp_path / "spec.yaml", robot).act(obs, Command(1.0)).tolist() == [2.0, 2.0]
    assert resolve_controller("default", robot).gain == 2.0
    assert resolve_controller("raw", robot).gain == 1.0
    with pytest.raises(LookupFailed) as err:
        resolve_controller("nope", robot)
    assert "default, hold, raw" in str(err.value)


# -- every shipped profile and controller ------------------------------------------------------

def _needs_data(monkeypatch, robot_name):
    """Point the shipped profiles at ../shared; skip robots whose model is not there."""
    for var, folder in DATA_DIRS.items():
        if folder.is_dir():
            monkeypatch.setenv(var, str(folder))
    try:
        load_profile(shipped_profiles()[robot_name]).mjcf_path()
    except ValidationError:
        pytest.skip(f"the model of robot {robot_name!r} is not available")


@pytest.mark.shared
@pytest.mark.parametrize("robot_name", sorted(shipped_profiles()))
def test_shipped_profile_fits_its_model(robot_name, monkeypatch):
    _needs_data(monkeypatch, robot_name)
    assert check_profile(robot_name) == []


@pytest.mark.shared
@pytest.mark.parametrize("robot_name, controller_name", iter_shipped_controllers())
def test_shipped_controller_honours_interface(robot_name, controller_name, monkeypatch):
    _needs_data(monkeypatch, robot_name)
    robot = SimRobot.from_profile(robot_name)
    try:
        controller = resolve_controller(controller_name, robot)
    except NotAvailable as exc:   # e.g. a TorchScript policy without torch
        pytest.skip(str(exc))
    spy = Spy(controller)
    command = Command(0.5, 0.0, 0.0)
    check_controller(spy, robot, seconds=0.2, command=command)   # raises on any problem
    steps = max(2, round(0.2 * controller.rate_hz))
    assert spy.resets == [7, 7]                                   # the checker's default seed, both runs
    assert len(spy.commands) == 2 * steps and set(spy.commands) == {command}
