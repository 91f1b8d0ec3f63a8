"""Policy adapters: the roadrunner LSTM (numpy and torch) and the generic policy spec."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from paths import SHARED
from sawbench.errors import ValidationError
from sawbench.sim.adapters.roadrunner import NumpyLSTM, RoadrunnerController, load_network
from sawbench.sim.controller import STAND, Command
from sawbench.sim.profile import resolve_profile
from sawbench.sim.registry import resolve_controller
from sawbench.sim.robot import SimRobot

DIGIT = SHARED / "third_party" / "roadrunner-digit"
T1 = SHARED / "third_party" / "booster-t1"


def _sigmoid(x):
    return 1 / (1 + math.exp(-x))


def random_lstm_weights(rng, n_in, hidden, n_out, layers=2):
    w = {}
    for k in range(layers):
        w[f"lstm.weight_ih_l{k}"] = rng.normal(0, 0.5, (4 * hidden, n_in if k == 0 else hidden)).astype(np.float32)
        w[f"lstm.weight_hh_l{k}"] = rng.normal(0, 0.5, (4 * hidden, hidden)).astype(np.float32)
        w[f"lstm.bias_ih_l{k}"] = rng.normal(0, 0.5, 4 * hidden).astype(np.float32)
        w[f"lstm.bias_hh_l{k}"] = rng.normal(0, 0.5, 4 * hidden).astype(np.float32)
    w["means.weight"] = rng.normal(0, 0.5, (n_out, hidden)).astype(np.float32)
    w["means.bias"] = rng.normal(0, 0.5, n_out).astype(np.float32)
    return w


def test_numpy_lstm_one_unit_by_hand():
    # one layer, one unit, one input: gates i, f, g, o have weights 1, 2, 3, 4 and no bias
    w = {"lstm.weight_ih_l0": np.array([[1.0], [2.0], [3.0], [4.0]], np.float32),
         "lstm.weight_hh_l0": np.zeros((4, 1), np.float32),
         "lstm.bias_ih_l0": np.zeros(4, np.float32), "lstm.bias_hh_l0": np.zeros(4, np.float32),
         "means.weight": np.array([[2.0]], np.float32), "means.bias": np.array([0.5], np.float32)}
    net = NumpyLSTM(w, layers=1)
    x = 0.3
    c = _sigmoid(1 * x) * math.tanh(3 * x)           # f * c0 (= 0) + i * g
    h = _sigmoid(4 * x) * math.tanh(c)
    assert net(np.array([x]))[0] == pytest.approx(2 * h + 0.5, rel=1e-6)
    c2 = _sigmoid(2 * x) * c + _sigmoid(x) * math.tanh(3 * x)   # the cell state carries over
    assert net(np.array([x]))[0] == pytest.approx(2 * _sigmoid(4 * x) * math.tanh(c2) + 0.5, rel=1e-6)


def test_numpy_lstm_matches_torch():
    torch = pytest.importorskip("torch")
    rng = np.random.default_rng(0)
    w = random_lstm_weights(rng, 7, 5, 3)
    net = NumpyLSTM(w, layers=2)
    lstm = torch.nn.LSTM(7, 5, num_layers=2)
    lstm.load_state_dict({k[5:]: torch.from_numpy(v) for k, v in w.items() if k.startswith("lstm.")})
    state = None
    for _ in range(6):
        x = rng.normal(size=7).astype(np.float32)
        with torch.no_grad():
            y, state = lstm(torch.from_numpy(x).view(1, 1, -1), state)
        ref = w["means.weight"] @ y[0, 0].numpy() + w["means.bias"]
        np.testing.assert_allclose(net(x), ref, atol=2e-6)


# -- Digit (roadrunner) ----------------------------------------------------------------------

@pytest.fixture
def digit(monkeypatch):
    if not DIGIT.is_dir():
        pytest.skip("../shared roadrunner-digit is not available")
    monkeypatch.setenv("SAWBENCH_DIGIT_DIR", str(DIGIT))
    return SimRobot.from_profile("digit")


def numpy_controller(robot, name):
    """The shipped spec with the numpy backend, as used when torch is absent."""
    auto = resolve_controller(name, robot)
    return RoadrunnerController(auto.spec, load_network(DIGIT / "policies" / name, "numpy"),
                                robot.actuator_names(), robot.profile.base_body)


def run(robot, controller, phases, seed=0):
    robot.reset(seed)
    controller.reset(robot.model, seed)
    n = int(round(1 / (controller.rate_hz * robot.physics_dt_s)))
    for command, seconds in phases:
        for _ in range(int(round(seconds * controller.rate_hz))):
            robot.step(controller.act(robot.observation(), command), n)
            assert robot.fall_reason() is None


@pytest.mark.shared
def test_digit_observation_indices_match_roadrunner_constants(digit):
    constants = json.loads((DIGIT / "digit_constants.json").read_text())
    for name, n_in in [("single-contact", 70), ("clock", 76)]:
        c = numpy_controller(digit, name)
        c.reset(digit.model, 0)
        assert c.motor_qpos.tolist() == constants["motor_qpos_idx"]
        assert c.motor_qvel.tolist() == constants["motor_qvel_idx"]
        assert c.passive_qpos.tolist() == constants["passive_qpos_idx"]
        assert c.passive_qvel.tolist() == constants["passive_qvel_idx"]
        assert c.observation_vector(digit.observation(), STAND).shape == (n_in,)
    # the profile's drive is roadrunner's: kd became the joints' damping
    np.testing.assert_array_equal(digit.model.dof_damping[constants["motor_qvel_idx"]], constants["kd"])
    assert digit.model.opt.disableflags == 0


@pytest.mark.shared
def test_digit_heading_reference_starts_at_yaw_and_integrates_turn_rate(monkeypatch):
    if not DIGIT.is_dir():
        pytest.skip("../shared roadrunner-digit is not available")
    monkeypatch.setenv("SAWBENCH_DIGIT_DIR", str(DIGIT))
    profile = resolve_profile("digit")
    profile.standing_pose.base_yaw_rad = 1.3
    robot = SimRobot(profile)
    c = numpy_controller(robot, "single-contact")
    c.reset(robot.model, 0)
    obs = robot.observation()
    x = c.observation_vector(obs, STAND)
    np.testing.assert_allclose(x[:4], [1, 0, 0, 0], atol=1e-12)   # yaw removed, not the world frame
    turn = Command(0.0, 0.0, 0.5)
    c.act(obs, turn)
    c.act(obs, turn)
    assert c.psi_ref == pytest.approx(1.3 + 2 * 0.5 / 50)
    x = c.observation_vector(obs, turn)
    # q_z(-psi_ref) * q_z(1.3) is a pure yaw of -0.02 rad
    np.testing.assert_allclose(x[:4], [math.cos(0.01), 0, 0, -math.sin(0.01)], atol=1e-12)
    np.testing.assert_allclose(x[67:70], [0.0, 0.0, 0.5])


@pytest.mark.shared
def test_digit_clock_inputs_and_phase(digit):
    c = numpy_controller(digit, "clock")
    c.reset(digit.model, 3)
    phi0 = np.random.default_rng(3).uniform(0, 0.7)
    assert c.phase_s == pytest.approx(phi0)
    obs = digit.observation()
    x = c.observation_vector(obs, STAND)
    angle = 2 * math.pi * phi0 / 0.7
    np.testing.assert_allclose(x[70:], [0.5, 0.5, 0.0, 0.5, math.sin(angle), math.cos(angle)])
    for _ in range(40):   # 0.8 s: the phase wraps once
        c.act(obs, STAND)
    assert c.phase_s == pytest.approx((phi0 + 0.8) % 0.7)


@pytest.mark.shared
def test_digit_torch_and_numpy_weights_agree(digit):
    pytest.importorskip("torch")
    for name in ("single-contact", "clock"):
        ct = resolve_controller(name, digit)
        assert type(ct.net).__name__ == "TorchLSTM"
        cn = numpy_controller(digit, name)
        digit.reset(0)
        ct.reset(digit.model, 0)
        cn.reset(digit.model, 0)
        worst = 0.0
        for _ in range(50):
            obs = digit.observation()
            a, b = ct.act(obs, Command(1.0)), cn.act(obs, Command(1.0))
            worst = max(worst, float(np.abs(a - b).max()))
            digit.step(a, 40)
        assert worst < 5e-6


@pytest.mark.shared
def test_digit_single_contact_stands_without_torch(digit):
    c = numpy_controller(digit, "single-contact")
    run(digit, c, [(STAND, 2.0)])
    # the interface document: settles at a torso height of about 0.978 m, barely moves
    assert digit.base_position()[2] == pytest.approx(0.978, abs=0.01)
    assert np.linalg.norm(digit.base_position()[:2]) < 0.03


@pytest.mark.shared
def test_digit_single_contact_walks_forward(digit):
    c = numpy_controller(digit, "single-contact")
    run(digit, c, [(Command(1.0), 3.0)])
    x, y = digit.base_position()[:2]
    # commanded 3 m; the start-up costs a little (0.94 m/s average over 10 s in the interface document)
    assert 1.8 < x < 3.2 and abs(y) < 0.3


@pytest.mark.shared
def test_digit_turns_by_growing_heading_error(digit):
    c = numpy_controller(digit, "single-contact")
    digit.reset(0)
    c.reset(digit.model, 0)
    yaws = [digit.base_yaw()]
    for _ in range(100):   # 2 s at 0.5 rad/s: 57.3 deg commanded
        digit.step(c.act(digit.observation(), Command(0.0, 0.0, 0.5)), 40)
        yaws.append(digit.base_yaw())
    turned = math.degrees(np.unwrap(yaws)[-1] - yaws[0])
    assert 35 < turned < 65


# -- generic policy spec (Booster T1) ------------------------------------------------------------

@pytest.fixture
def t1(monkeypatch):
    if not T1.is_dir():
        pytest.skip("../shared booster-t1 is not available")
    pytest.importorskip("torch")
    monkeypatch.setenv("SAWBENCH_T1_DIR", str(T1))
    robot = SimRobot.from_profile("booster_t1")
    return robot, resolve_controller("walk", robot)


@pytest.mark.shared
def test_t1_observation_layout(t1):
    robot, c = t1
    c.reset(robot.model, 0)
    robot.reset(0)
    obs = robot.observation()
    x = c.observation_vector(obs, STAND)
    assert x.shape == (47,)
    np.testing.assert_allclose(x[0:3], [0, 0, -1], atol=1e-9)     # upright: gravity straight down
    np.testing.assert_allclose(x[3:11], 0, atol=1e-9)             # no rotation; stand: no command, no clock
    np.testing.assert_allclose(x[11:23], 0, atol=1e-9)            # standing pose = default pose
    walk = Command(0.8, 0.0, 0.1)
    x = c.observation_vector(obs, walk)
    np.testing.assert_allclose(x[6:11], [0.8, 0.0, 0.1, 1.0, 0.0])   # command, cos/sin of phase 0
    c.act(obs, walk)
    x = c.observation_vector(obs, walk)
    phase = 1.5 / 50
    np.testing.assert_allclose(x[9:11], [math.cos(2 * math.pi * phase), math.sin(2 * math.pi * phase)])
    np.testing.assert_allclose(x[35:47], c.last_action)
    assert np.all(np.abs(c.last_action) <= 1.0)
    # the spec's gains replaced the profile's (ankle kd 1)
    assert robot.drive.kd.tolist() == [5, 5, 5, 5, 1, 1] * 2


@pytest.mark.shared
def test_t1_stands_and_walks(t1):
    robot, c = t1
    run(robot, c, [(STAND, 1.0)])
    assert np.linalg.norm(robot.base_position()[:2]) < 0.05
    run(robot, c, [(STAND, 0.5), (Command(0.8), 2.5)])
    assert robot.base_position()[0] > 1.0


def test_spec_errors_point_at_the_line(tmp_path):
    from sawbench.sim.adapters.policy_spec import controller_from_spec
    from sawbench.yamlio import load_yaml
    path = tmp_path / "p.yaml"
    path.write_text("kind: policy\npolicy: x.onnx\ndecimation: 4\ndefault_pose_rad: [0]\n"
                    "observation:\n  - {term: gait_phase}\n  - {term: joint_speed}\n")
    data, lines = load_yaml(path)
    with pytest.raises(ValidationError) as err:
        controller_from_spec(data, path, lines, robot=None)
    assert "p.yaml:7: observation.1.term" in str(err.value)
    path.write_text("kind: policy\npolicy: x.onnx\ndecimation: 4\ndefault_pose_rad: [0]\n"
                    "observation:\n  - {term: gait_phase}\n")
    data, lines = load_yaml(path)
    with pytest.raises(ValidationError, match="gait_phase observation term needs a gait section"):
        controller_from_spec(data, path, lines, robot=None)


def test_onnx_and_torchscript_runners_agree(tmp_path):
    torch = pytest.importorskip("torch")
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    from sawbench.sim.adapters.network import NetworkRunner as _Runner
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(6, 16), torch.nn.ELU(), torch.nn.Linear(16, 3))
    example = torch.zeros(1, 6)
    torch.jit.trace(net, example).save(str(tmp_path / "p.pt"))
    torch.onnx.export(net, example, str(tmp_path / "p.onnx"), input_names=["obs"], dynamo=False)
    x = np.linspace(-1, 1, 6)
    with torch.no_grad():
        ref = net(torch.tensor(x, dtype=torch.float32)[None]).numpy()[0]
    np.testing.assert_allclose(_Runner(tmp_path / "p.pt", "auto")(x), ref, atol=1e-6)
    np.testing.assert_allclose(_Runner(tmp_path / "p.onnx", "auto")(x), ref, atol=1e-5)
