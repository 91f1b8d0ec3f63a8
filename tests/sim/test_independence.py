"""Independent simulated trials: recurrent policies start every trial with a cleared memory.

The policies are small LSTM TorchScript modules built here, in the style of the Unitree
G1 LSTM policies of unitree_rl_gym (the memory held in buffers between calls, a
``reset_memory()`` method, a 0.8 s phase clock among the inputs), run through the
generic policy spec on the glider (tests/sim/toy_robots.py) with PD drives and an IMU.
"""
from __future__ import annotations

import hashlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from sawbench.campaign import plan_campaign  # noqa: E402
from sawbench.errors import ValidationError  # noqa: E402
from sawbench.records import Store  # noqa: E402
from sawbench.sim import runner  # noqa: E402
from sawbench.sim.checker import check_controller, check_loaded_controller  # noqa: E402
from sawbench.sim.controller import STAND, Command  # noqa: E402
from sawbench.sim.registry import resolve_controller  # noqa: E402
from sawbench.sim.robot import SimRobot  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import toy_robots as toys  # noqa: E402

HIDDEN = 16
N_JOINTS = 3          # the glider's x, y and yaw
N_INPUTS = 20         # 3 gyro + 3 gravity + 3 command + 3·3 joints and last action + sin, cos of the phase
PERIOD_S = 0.8        # the G1 policies' gait clock
RATE_HZ = 50.0


class G1StylePolicy(torch.nn.Module):
    """An LSTM whose memory lives in buffers and is carried from one call to the next."""

    def __init__(self, n_in: int = N_INPUTS, n_out: int = N_JOINTS, hidden: int = HIDDEN):
        super().__init__()
        self.memory = torch.nn.LSTM(n_in, hidden, num_layers=1)
        self.actor = torch.nn.Linear(hidden, n_out)
        self.register_buffer("hidden_state", torch.zeros(1, 1, hidden))
        self.register_buffer("cell_state", torch.zeros(1, 1, hidden))

    def forward(self, x):
        y, (h, c) = self.memory(x.unsqueeze(0), (self.hidden_state, self.cell_state))
        self.hidden_state[:] = h
        self.cell_state[:] = c
        return self.actor(y.squeeze(0))

    @torch.jit.export
    def reset_memory(self):
        self.hidden_state[:] = 0.0
        self.cell_state[:] = 0.0


class ForgetfulPolicy(G1StylePolicy):
    """Has a reset_memory() that clears nothing."""

    @torch.jit.export
    def reset_memory(self):
        pass


class NoResetPolicy(torch.nn.Module):
    """Memory in buffers and no method to clear it: reloaded at every reset."""

    def __init__(self, stateful: G1StylePolicy):
        super().__init__()
        self.memory, self.actor = stateful.memory, stateful.actor
        self.register_buffer("hidden_state", torch.zeros(1, 1, HIDDEN))
        self.register_buffer("cell_state", torch.zeros(1, 1, HIDDEN))

    def forward(self, x):
        y, (h, c) = self.memory(x.unsqueeze(0), (self.hidden_state, self.cell_state))
        self.hidden_state[:] = h
        self.cell_state[:] = c
        return self.actor(y.squeeze(0))


class ExplicitStatePolicy(torch.nn.Module):
    """The same network with its memory passed in and out (the ONNX-style interface)."""

    def __init__(self, stateful: G1StylePolicy):
        super().__init__()
        self.memory, self.actor = stateful.memory, stateful.actor

    def forward(self, x, h, c):
        y, (h2, c2) = self.memory(x.unsqueeze(0), (h, c))
        return self.actor(y.squeeze(0)), h2, c2


SENSORS = """  <sensor>
    <gyro name="imu-gyro" site="rope"/>
    <framequat name="imu-quat" objtype="site" objname="rope"/>
  </sensor>
</mujoco>
"""

SPEC = """\
kind: policy
description: G1-style LSTM (memory between calls, 0.8 s phase clock), built by the test
policy: %(policy)s
decimation: 10
default_pose_rad: [0, 0, 0]
action: {scale: 0.1}
gait: {frequency_hz: 1.25, stop_when_standing: false, zero_command_when_stopped: false}
observation:
  - {term: base_ang_vel, source: "sensor:imu-gyro", scale: 0.25}
  - {term: projected_gravity, source: "sensor:imu-quat"}
  - {term: command, scale: [2.0, 2.0, 0.25]}
  - {term: joint_pos}
  - {term: joint_vel, scale: 0.05}
  - {term: last_action}
  - {term: gait_phase, functions: [sin, cos]}
%(extra)s"""

EXPLICIT = """\
recurrent:
  hidden_state:
    - {input: h, output: h_out, shape: [1, 1, %d]}
    - {input: c, output: c_out, shape: [1, 1, %d]}
""" % (HIDDEN, HIDDEN)


def write_robot(folder: Path) -> Path:
    """The glider with PD drives on its three joints and an IMU at the rope site."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "glider.xml").write_text(toys.GLIDER_XML.replace("</mujoco>\n", SENSORS))
    profile = toys.GLIDER_PROFILE.replace("actuation: {mode: torque}",
                                          "actuation: {mode: pd, kp: [400, 400, 30], kd: [80, 80, 5]}")
    path = folder / "glider.yaml"
    path.write_text(profile % {"yaw": 0.0})
    return path


def policy(seed: int = 3) -> G1StylePolicy:
    torch.manual_seed(seed)
    return G1StylePolicy()


def write_spec(folder: Path, module: torch.nn.Module, name: str, extra: str = "") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    torch.jit.script(module).save(str(folder / f"{name}.pt"))
    path = folder / f"{name}.yaml"
    path.write_text(SPEC % {"policy": f"{name}.pt", "extra": extra})
    return path


@pytest.fixture
def setup(tmp_path):
    return write_robot(tmp_path / "robot"), tmp_path / "policies"


def episode(robot, controller, command: Command, calls: int, reset: bool = True):
    """(policy inputs, raw actions) of ``calls`` policy steps from the standing pose."""
    robot.reset(0)
    if reset:
        controller.reset(robot.model, 0)
    inputs, actions = [], []
    for _ in range(calls):
        obs = robot.observation()
        inputs.append(controller.observation_vector(obs, command))
        targets = controller.act(obs, command)
        actions.append(np.array(controller.last_action))
        robot.step(targets, 10)
    return np.array(inputs), np.array(actions)


def by_hand(module: G1StylePolicy, inputs: np.ndarray) -> np.ndarray:
    """The same network in plain torch, its state carried explicitly from zeros."""
    lstm = torch.nn.LSTM(N_INPUTS, HIDDEN)
    lstm.load_state_dict({k[len("memory."):]: v for k, v in module.state_dict().items() if k.startswith("memory.")})
    head = torch.nn.Linear(HIDDEN, N_JOINTS)
    head.load_state_dict({"weight": module.actor.weight, "bias": module.actor.bias})
    state, out = None, []
    with torch.no_grad():
        for x in inputs:
            y, state = lstm(torch.tensor(x, dtype=torch.float32).view(1, 1, -1), state)
            out.append(head(y[0, 0]).numpy())
    return np.array(out, dtype=float)


# -- the G1-style policy ------------------------------------------------------------------------

def test_g1_style_policy_carries_its_memory_within_a_trial_and_clears_it_between(setup):
    profile, folder = setup
    module = policy()
    spec = write_spec(folder, module, "g1")
    robot = SimRobot.from_profile(str(profile))
    c = resolve_controller(str(spec), robot)
    assert c.obs_dim == N_INPUTS
    assert c.runner.reset_mode == "method"
    walk = Command(0.5, 0.0, 0.3)
    # straight after loading, without a reset of ours: the load's shape probe left nothing behind
    inputs, actions = episode(robot, c, walk, 30, reset=False)
    np.testing.assert_allclose(actions, by_hand(module, inputs), atol=1e-6)
    # the memory matters: the same inputs from a zero state at every call give other actions
    memoryless = np.array([by_hand(module, x[None])[0] for x in inputs])
    assert np.max(np.abs(memoryless[1:] - actions[1:])) > 1e-3
    # the phase clock: sin, cos of 2π·k·(1.25 Hz / 50 Hz), 40 calls per 0.8 s period
    k = np.arange(30)
    np.testing.assert_allclose(inputs[:, -2], np.sin(2 * math.pi * k / (PERIOD_S * RATE_HZ)), atol=1e-12)
    np.testing.assert_allclose(inputs[:, -1], np.cos(2 * math.pi * k / (PERIOD_S * RATE_HZ)), atol=1e-12)
    # another trial from a reset is the same trial again, bit for bit
    again_inputs, again = episode(robot, c, walk, 30)
    assert np.array_equal(again, actions) and np.array_equal(again_inputs, inputs)
    # the clock runs while standing too (stop_when_standing: false)
    stand_inputs, _ = episode(robot, c, STAND, 11)
    assert stand_inputs[10, -2:] == pytest.approx([1.0, 0.0], abs=1e-12)   # a quarter period
    notes: list[str] = []
    check_controller(c, robot, notes=notes)
    assert "memory: at every reset the policy calls reset_memory()" in notes


def test_explicit_hidden_state_is_zeroed_at_reset_and_fed_back(setup):
    profile, folder = setup
    module = policy()
    robot = SimRobot.from_profile(str(profile))
    stateful = resolve_controller(str(write_spec(folder, module, "g1")), robot)
    explicit = resolve_controller(str(write_spec(folder, ExplicitStatePolicy(module), "explicit", EXPLICIT)), robot)
    assert explicit.runner.reset_mode == "hidden_state"
    assert explicit.runner.describe_reset() == "zeroes its hidden state (h, c)"
    walk = Command(0.4, 0.1, 0.0)
    _, ref = episode(robot, stateful, walk, 25)
    _, first = episode(robot, explicit, walk, 25)
    _, second = episode(robot, explicit, walk, 25)
    np.testing.assert_allclose(first, ref, atol=1e-6)
    assert np.array_equal(first, second)


def test_a_module_without_reset_method_is_loaded_afresh_at_every_reset(setup):
    profile, folder = setup
    module = policy()
    robot = SimRobot.from_profile(str(profile))
    c = resolve_controller(str(write_spec(folder, NoResetPolicy(module), "plain")), robot)
    assert c.runner.reset_mode == "reload"
    walk = Command(0.4, 0.0, 0.0)
    inputs, first = episode(robot, c, walk, 20)
    _, second = episode(robot, c, walk, 20)
    assert np.array_equal(first, second)
    np.testing.assert_allclose(first, by_hand(module, inputs), atol=1e-6)
    check_loaded_controller(c, robot, "plain.yaml")   # passes: raises on a difference


def test_a_policy_that_keeps_its_memory_fails_the_load_check(setup):
    profile, folder = setup
    robot = SimRobot.from_profile(str(profile))
    for name, module, extra in [("forgetful", ForgetfulPolicy(), ""),
                                ("claims-stateless", policy(), "recurrent: {reset: none}\n")]:
        spec = write_spec(folder, module, name, extra)
        c = resolve_controller(str(spec), robot)
        with pytest.raises(ValidationError) as err:
            check_loaded_controller(c, robot, str(spec))
        text = str(err.value)
        assert f"controller spec {str(spec)!r} cannot be simulated" in text
        assert "not deterministic: two runs from a reset with seed 7 differ from call 1 of 10" in text
        assert "reset_memory()" in text and "recurrent.hidden_state" in text


def test_reset_method_must_exist_when_asked_for(setup):
    profile, folder = setup
    robot = SimRobot.from_profile(str(profile))
    spec = write_spec(folder, NoResetPolicy(policy()), "nomethod", "recurrent: {reset: method}\n")
    with pytest.raises(ValidationError, match="has no reset_memory\\(\\) method"):
        resolve_controller(str(spec), robot)
    spec = write_spec(folder, ExplicitStatePolicy(policy()), "noshape",
                      "recurrent: {hidden_state: [{input: h, output: h_out}, {input: c, output: c_out}]}\n")
    with pytest.raises(ValidationError, match="TorchScript states need a shape"):
        resolve_controller(str(spec), robot)


# -- campaigns ------------------------------------------------------------------------------------

PROTOCOLS = {
    "v.yaml": "test: velocity\nvelocity_x_m_s: 0.5\nduration_s: 1\ntrials: 2\nsettle_s: 0.3\n"
              "settle_after_s: 0.3\nsim: {init_qpos_noise: 0.002}\n",
    "r.yaml": "test: rotation\nomega_rad_s: 0.5\ndurations_s: [1]\ntrials: 2\nsettle_s: 0.3\n"
              "settle_after_s: 0.3\nsim: {init_qpos_noise: 0.002}\n",
}


def plan(tmp_path: Path, name: str):
    for file, text in PROTOCOLS.items():
        (tmp_path / file).write_text(text)
    return plan_campaign([tmp_path / f for f in PROTOCOLS], ["g1"], tmp_path / name, seed=5)


def records(campaign_dir) -> dict:
    with Store.open(campaign_dir) as st:
        return {tid: rec.model_dump(exclude={"recorded_at", "campaign_id"}) for tid, rec in st.current().items()}


@pytest.mark.slow
def test_records_do_not_depend_on_workers_or_trial_order(setup, tmp_path):
    profile, folder = setup
    spec = str(write_spec(folder, policy(), "g1"))
    kw = dict(robot=str(profile), controller=spec, progress=False)
    one, two, back = plan(tmp_path, "one"), plan(tmp_path, "two"), plan(tmp_path, "back")
    runner._CACHE.clear()
    runner.simulate_campaign(one.path, workers=1, **kw)
    assert runner.simulate_campaign(two.path, workers=2, **kw).workers == 2
    ids = [t.trial_id for t in back.schedule]
    runner._CACHE.clear()
    for tid in reversed(ids):   # one process, the loaded policy reused, the last trial first
        runner.simulate_campaign(back.path, workers=1, trial_ids=[tid], **kw)
    a, b, c = records(one.path), records(two.path), records(back.path)
    assert sorted(a) == sorted(ids) and a.keys() == b.keys() == c.keys()
    assert {r["status"] for r in a.values()} == {"done"}
    for tid in ids:
        assert a[tid] == b[tid], tid
        assert a[tid] == c[tid], tid
    # the policy's memory moves the glider: repeats differ only by their seeded noise
    distances = [a[t]["distance_m"] for t in ids if t.startswith("velocity")]
    assert len(set(distances)) == 2
    # the records name the network's weights and the model's files (here the one MJCF file)
    sim = a[ids[0]]["sim"]
    assert sim["controller"]["policy_sha256"] == hashlib.sha256((folder / "g1.pt").read_bytes()).hexdigest()[:16]
    xml = (profile.parent / "glider.xml").read_bytes()
    by_hand = hashlib.sha256(b"glider.xml\0" + len(xml).to_bytes(8, "little") + xml).hexdigest()
    assert sim["robot"]["model_sha256"] == by_hand[:16]


def test_simulate_refuses_a_policy_that_does_not_reset(setup, tmp_path):
    profile, folder = setup
    spec = str(write_spec(folder, ForgetfulPolicy(), "forgetful"))
    c = plan(tmp_path, "camp")
    runner._CACHE.clear()
    with pytest.raises(ValidationError) as err:
        runner.simulate_campaign(c.path, robot=str(profile), controller=spec, progress=False)
    assert f"controller spec {spec!r} cannot be simulated" in str(err.value)
    assert "not deterministic" in str(err.value)
    assert records(c.path) == {}


# -- ONNX ----------------------------------------------------------------------------------------

def export_onnx(module: G1StylePolicy, path: Path) -> None:
    pytest.importorskip("onnx")
    zero = torch.zeros(1, 1, HIDDEN)
    torch.onnx.export(ExplicitStatePolicy(module), (torch.zeros(1, N_INPUTS), zero, zero), str(path),
                      input_names=["obs", "h_in", "c_in"], output_names=["actions", "h_out", "c_out"],
                      dynamo=False)


def test_onnx_hidden_state_is_zeroed_at_reset_and_fed_back(setup):
    pytest.importorskip("onnxruntime")
    profile, folder = setup
    module = policy()
    robot = SimRobot.from_profile(str(profile))
    stateful = resolve_controller(str(write_spec(folder, module, "g1")), robot)
    export_onnx(module, folder / "g1.onnx")
    spec = folder / "g1-onnx.yaml"
    spec.write_text(SPEC % {"policy": "g1.onnx", "extra": "recurrent:\n  hidden_state:\n"
                            "    - {input: h_in, output: h_out}\n    - {input: c_in, output: c_out}\n"})
    c = resolve_controller(str(spec), robot)
    assert c.runner.reset_mode == "hidden_state" and c.runner.shapes == [[1, 1, HIDDEN]] * 2
    walk = Command(0.5, 0.0, 0.2)
    _, ref = episode(robot, stateful, walk, 25)
    _, first = episode(robot, c, walk, 25)
    _, second = episode(robot, c, walk, 25)
    np.testing.assert_allclose(first, ref, atol=1e-5)
    assert np.array_equal(first, second)
    # the same model without the declaration: its state inputs are named in the refusal
    spec.write_text(SPEC % {"policy": "g1.onnx", "extra": ""})
    with pytest.raises(ValidationError, match=r"undeclared: \['h_in', 'c_in'\]"):
        resolve_controller(str(spec), robot)


def test_simulate_check_prints_how_the_policy_resets_and_refuses_one_that_does_not(setup, tmp_path):
    from typer.testing import CliRunner

    from sawbench.cli.main import app
    profile, folder = setup
    (tmp_path / "v.yaml").write_text(PROTOCOLS["v.yaml"])
    good = write_spec(folder, policy(), "g1")
    bad = write_spec(folder, ForgetfulPolicy(), "forgetful")
    args = ["simulate", str(tmp_path / "v.yaml"), "--robot", str(profile), "--check", "--controller"]
    ok = CliRunner().invoke(app, args + [str(good)])
    assert ok.exit_code == 0, ok.output
    assert f"controller {good}: ok" in ok.output
    assert "memory: at every reset the policy calls reset_memory()" in ok.output
    assert "torque limit fx (joint x): no limit" in ok.output
    refused = CliRunner().invoke(app, args + [str(bad)])
    assert refused.exit_code == 2, refused.output
    assert f"controller {bad}: 3 problem(s)" in refused.output
    assert "problem: not deterministic: two runs from a reset with seed 7 differ from call 1 of 15" in refused.output
    assert "declare its recurrent.hidden_state" in refused.output
