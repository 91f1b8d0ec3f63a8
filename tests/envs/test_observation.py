"""The env's observation and action are the generic adapter's: checked by hand from MuJoCo's
data, and against `simulate`'s own loop running the same network through a spec file."""
from __future__ import annotations

import sys
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
import sawbench.envs  # noqa: E402,F401
from recipes import WALK, write_recipe  # noqa: E402
from sawbench.reward import load_recipe, sample_commands, sample_domain  # noqa: E402
from sawbench.sim.episode import Episode  # noqa: E402
from sawbench.sim.registry import resolve_controller  # noqa: E402
from sawbench.sim.robot import SimRobot  # noqa: E402


def _by_hand(env, command, last_action) -> np.ndarray:
    """The training spec's observation, from MuJoCo's data and the biped's XML.

    After ``mj_step`` the body frames in ``data`` are those of the step's start; the
    observation is of the state the step ended in, so the frames are recomputed (on a copy).
    """
    m = env.robot.model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = env.robot.data.qpos, env.robot.data.qvel
    mujoco.mj_forward(m, d)
    base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    gravity = d.xmat[base].reshape(3, 3).T @ np.array([0.0, 0.0, -1.0])
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, base, vel, 1)   # local frame: (ω, v)
    stand = m.key("stand").qpos
    names = [f"{side}_{j}" for side in ("left", "right")
             for j in ("hip_roll", "hip_yaw", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")]
    qadr = [m.jnt_qposadr[m.joint(n).id] for n in names]
    vadr = [m.jnt_dofadr[m.joint(n).id] for n in names]
    x = np.concatenate([gravity, vel[:3], command, d.qpos[qadr] - stand[qadr], 0.1 * d.qvel[vadr],
                        np.clip(last_action, -1, 1)])
    return np.clip(x, -100, 100).astype(np.float32)


def test_observation_by_hand_along_an_episode(tmp_path):
    path = write_recipe(tmp_path, WALK, duration_s=16.0)
    env = gymnasium.make("sawbench/SaW-v0", robot="default-biped", recipe=path).unwrapped
    seed = 21
    obs, _ = env.reset(seed=seed)
    # the episode's commands, drawn again: the generator of the seed, domain first, then commands
    rng = np.random.default_rng(seed)
    sample_domain(load_recipe(path), rng)
    commands = sample_commands(load_recipe(path), rng).command
    np.testing.assert_allclose(obs, _by_hand(env, commands[0], np.zeros(12)), atol=1e-6)
    actions = np.random.default_rng(1).uniform(-1.3, 1.3, (40, 12))     # beyond the clip, too
    for k, action in enumerate(actions):
        obs, _, terminated, _, _ = env.step(action)
        np.testing.assert_allclose(obs, _by_hand(env, commands[k + 1], action), atol=1e-5, rtol=1e-6)
        if terminated:
            break
    assert k > 5


def _tiny_onnx(path: Path, n_in: int, n_out: int, seed: int = 0) -> None:
    """action = tanh(obs·W + b), W and b small and random: a stand-in for a trained network."""
    onnx = pytest.importorskip("onnx")
    from onnx import TensorProto, helper, numpy_helper
    rng = np.random.default_rng(seed)
    w = numpy_helper.from_array(rng.normal(0, 0.05, (n_in, n_out)).astype(np.float32), "W")
    b = numpy_helper.from_array(rng.normal(0, 0.05, (n_out,)).astype(np.float32), "B")
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["obs", "W"], ["xw"]), helper.make_node("Add", ["xw", "B"], ["y"]),
         helper.make_node("Tanh", ["y"], ["action"])], "tiny",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, [1, n_in])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, [1, n_out])], [w, b])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))


def test_a_network_runs_the_same_in_the_env_and_in_simulate(tmp_path):
    pytest.importorskip("onnxruntime")
    env = gymnasium.make("sawbench/SaW-v0", robot="default-biped", recipe=write_recipe(tmp_path)).unwrapped
    _tiny_onnx(tmp_path / "policy.onnx", env.observation_space.shape[0], env.action_space.shape[0])
    spec = {**env.controller_spec_template(), "policy": "policy.onnx"}
    (tmp_path / "controller.yaml").write_text(yaml.safe_dump(spec), encoding="utf-8")

    # simulate's side: a fresh robot, the spec through the registry, the episode loop
    robot = SimRobot.from_profile("default-biped")
    controller = resolve_controller(str(tmp_path / "controller.yaml"), robot)
    episode = Episode(robot, controller, seed=0)
    sim_qpos = []
    episode.run(50 * episode.substeps, on_control=lambda ep: sim_qpos.append(ep.robot.data.qpos.copy()))

    # the env's side, the same network called on the env's observations
    obs, _ = env.reset(seed=0)
    env_qpos = []
    for _ in range(50):
        obs, *_ = env.step(controller.runner(obs))
        env_qpos.append(env.robot.data.qpos.copy())
    assert episode.substeps == env.decimation == 20
    np.testing.assert_array_equal(np.array(env_qpos), np.array(sim_qpos))
    assert np.abs(np.array(sim_qpos)[-1] - np.array(sim_qpos)[0]).max() > 1e-3   # the robot moved
