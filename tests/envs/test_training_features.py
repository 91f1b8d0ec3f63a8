"""The authors' randomization, noise and first state in the environment, each checked on the robot."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import sawbench.envs  # noqa: E402,F401
from recipes import CALM, write_recipe  # noqa: E402
from sawbench.sim.controller import Command, Observation  # noqa: E402

ENV_ID = "sawbench/SaW-v0"


def _env(recipe, **kw):
    return gymnasium.make(ENV_ID, robot="default-biped", recipe=recipe, **kw).unwrapped


def _with(tmp_path, extra: str, name: str = "r.yaml", duration: float = 4.0) -> Path:
    return write_recipe(tmp_path, CALM + extra, duration_s=duration, name=name)


def test_the_batch_observation_equals_the_adapters_on_random_states():
    env = _env("clock")          # the clock's constant and phase inputs too
    env.reset(seed=0)
    batch, robot, controller = env.batch, env.robot, env.controller
    rng = np.random.default_rng(1)
    for _ in range(20):
        d = robot.data
        d.qpos[:] = robot.standing_qpos() + rng.normal(0, 0.2, robot.model.nq)
        d.qpos[3:7] /= np.linalg.norm(d.qpos[3:7])
        d.qvel[:] = rng.normal(0, 2.0, robot.model.nv)
        batch.qpos[0], batch.qvel[0] = d.qpos, d.qvel
        command = rng.uniform(-1, 1, 3)
        action = rng.uniform(-1, 1, 12)
        batch.command[0], batch.last_action[0], batch.phase[0] = command, action, rng.uniform()
        got = batch.obs.compute(batch.qpos, batch.qvel, batch.sensordata, batch.command, batch.last_action,
                                batch.phase, np.array([0]))[0]
        controller.last_action, controller.phase = action, batch.phase[0]
        obs = Observation(time_s=0.0, qpos=d.qpos, qvel=d.qvel, sensordata=d.sensordata)
        expected = controller.observation_vector(obs, Command(*command)).astype(np.float32)
        np.testing.assert_array_equal(got, expected)


def test_observation_noise_has_the_recipes_spread(tmp_path):
    quiet = _env(write_recipe(tmp_path, CALM, name="quiet.yaml"))
    noisy = _env(_with(tmp_path, "observation_noise: {orientation_rad: 0.05, angular_velocity_radps: 0.1, "
                                 "joint_position_rad: 0.01, joint_velocity_radps: 0.1}\n", "noisy.yaml"))
    diffs = np.array([noisy.reset(seed=s)[0] - quiet.reset(seed=s)[0] for s in range(400)])
    # the commands and the state are the same: the difference is the noise (joint velocity × 0.1)
    np.testing.assert_allclose(diffs[:, 3:6].std(axis=0), 0.1, rtol=0.15)
    np.testing.assert_allclose(diffs[:, 9:21].std(axis=0), 0.01, rtol=0.15)
    np.testing.assert_allclose(diffs[:, 21:33].std(axis=0), 0.01, rtol=0.15)
    np.testing.assert_array_equal(diffs[:, 6:9], 0)           # no noise on the command
    # the orientation turned by angles of sd 0.05: the gravity's x and y read about 0.05
    np.testing.assert_allclose(diffs[:, 0:2].std(axis=0), 0.05, rtol=0.2)


def test_the_torque_delay_runs_on_the_drives_delay_line():
    env = _env("sc")
    seen = set()
    for seed in range(12):
        _, info = env.reset(seed=seed)
        steps = info["domain"]["torque_delay_steps"]
        assert env.robot.drive.delay_steps == steps and env.batch.pd.delay[0] == steps
        seen.add(steps)
    assert seen == {2, 3}                                     # 2.0-3.5 ms at the biped's 1 kHz


def test_a_delayed_command_reaches_the_joints_that_many_physics_steps_later(tmp_path):
    kicks = []
    for delay in ("[0.0, 0.0]", "[0.003, 0.003]"):
        env = _env(_with(tmp_path, f"domain_randomization: {{torque_delay_s: {delay}}}\n", f"d{delay[1]}.yaml",
                         duration=0.2))
        env.reset(seed=0)
        action = np.zeros(12)
        action[3] = 1.0                                        # left knee: 0.5 rad of setpoint
        d = env.robot.data
        ctrl = []
        batch = env.batch
        for k in range(5):                                     # one physics step at a time
            batch.pd.step(np.array([0]), (batch.default + 0.5 * action)[None, :], np.array([1]))
            ctrl.append(d.ctrl[3])
        kicks.append(int(np.argmax(np.abs(np.array(ctrl)) > 100)))
    assert kicks == [0, 3]                                    # at once, and 3 steps of 1 ms later


def test_per_body_randomization_is_applied_from_the_model_as_built():
    env = _env("sc")
    m = env.robot.model
    env.reset(seed=0)
    # the nominal model: a neutral episode of a fresh robot
    fresh = mujoco.MjModel.from_xml_path(str(env.robot.profile.mjcf_path()))
    _, info = env.reset(seed=3)
    scale = np.array(info["domain"]["mass_scale"])
    np.testing.assert_allclose(m.body_mass[1:], fresh.body_mass[1:] * scale)
    # the biped draws from its own ranges in the sc recipe (recipes/sc.yaml, robots.default_biped)
    assert scale.min() >= 0.843 and scale.max() <= 1.157 and np.unique(scale).size == scale.size
    offset = np.array(info["domain"]["com_offset_m"])
    assert np.abs(offset).max() <= 0.031 and offset.shape == (m.nbody - 1, 3)
    np.testing.assert_allclose(m.body_ipos[1:], fresh.body_ipos[1:] + offset)
    floor = env.robot.floor_id
    roll, pitch = info["domain"]["floor_tilt_rad"]
    mujoco.mj_forward(m, env.robot.data)
    normal = env.robot.data.geom_xmat[floor].reshape(3, 3)[:, 2]
    assert math.degrees(math.acos(normal[2])) == pytest.approx(math.degrees(math.acos(math.cos(roll) * math.cos(pitch))),
                                                               abs=1e-6)
    feet = sorted(env.robot.foot_geom_ids)
    np.testing.assert_allclose(m.geom_solref[feet, 0], fresh.geom_solref[feet, 0] * info["domain"]["contact_stiffness_scale"])
    strength = info["domain"]["motor_strength"]
    np.testing.assert_allclose(m.actuator_gainprm[:, 0], strength)          # the biped's motors: gain 1


def test_a_robot_the_recipe_names_draws_from_its_own_ranges_and_others_from_the_recipes(tmp_path):
    extra = ("domain_randomization: {per_body: true, com_offset_m: 0.05, mass_scale_range: [0.75, 1.25]}\n"
             "robots:\n  ROBOT: {reason: test, domain_randomization: {com_offset_m: 0.01}}\n")
    def draws(robot_name):
        env = _env(_with(tmp_path, extra.replace("ROBOT", robot_name), name=f"{robot_name}.yaml"))
        got = [env.reset(seed=s)[1]["domain"] for s in range(4)]
        return np.array([d["com_offset_m"] for d in got]), np.array([d["mass_scale"] for d in got])
    own, own_mass = draws("default_biped")
    other, other_mass = draws("digit")                     # the biped is not named: the recipe's
    assert np.abs(own).max() <= 0.01 < 0.03 < np.abs(other).max() <= 0.05
    assert own_mass.min() < 0.8 and own_mass.max() > 1.2     # fields it does not name: the recipe's
    np.testing.assert_allclose(own, other * 0.01 / 0.05)     # the same draws, scaled (same seeds)


def test_motor_strength_scales_the_torque_the_reward_reads(tmp_path):
    env = _env(_with(tmp_path, "domain_randomization: {motor_strength_range: [0.9, 0.9]}\n"))
    env.reset(seed=0)
    env.step(np.full(12, 0.3))
    d = env.robot.data
    np.testing.assert_allclose(d.actuator_force, 0.9 * d.ctrl, rtol=1e-12)
    np.testing.assert_allclose(env.batch.readings.torque[0], 0.9 * d.ctrl, rtol=1e-12)


def test_the_first_state_is_turned_to_the_drawn_heading_and_the_encoders_offset(tmp_path):
    env = _env(_with(tmp_path, "initial_state: {heading_rad: [-3.14, 3.14]}\n"
                                "domain_randomization: {encoder_offset_rad: 0.05}\n"))
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        plan = env._plan
        q = env.robot.data.qpos[3:7]
        assert math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2)) == pytest.approx(
            plan.heading_rad, abs=1e-9)
        # the policy reads the standing pose through offset encoders
        np.testing.assert_allclose(obs[9:21], plan.encoder_offset_rad, atol=1e-7)
        np.testing.assert_allclose(obs[:3], [0, 0, -1], atol=1e-7)       # still upright


def test_the_policy_rate_jitter_shortens_steps_as_the_authors_env(tmp_path):
    env = _env(write_recipe(tmp_path, CALM.replace("control: {dt_s: 0.02, pd_dt_s: 0.0005}",
                                                   "control: {dt_s: 0.02, pd_dt_s: 0.0005, rate_jitter_hz: [0, 5]}"),
                            2.0, "j.yaml"))
    env.reset(seed=0)
    times = [env.robot.data.time]
    for _ in range(40):
        env.step(np.zeros(12))
        times.append(env.robot.data.time)
    steps = np.round(np.diff(times) / 0.001).astype(int)
    jitter = env._plan.rate_jitter_hz[:40]
    np.testing.assert_array_equal(steps, [int(1000 / (50 + j) + 1e-9) for j in jitter])   # int(1000 / 50..55)
    assert set(steps) == {18, 19, 20}


def test_step_after_the_end_and_before_a_reset_raises_gymnasiums_error(tmp_path):
    env = _env(write_recipe(tmp_path, duration_s=0.04))
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(12))
    env.reset(seed=0)
    env.step(np.zeros(12))
    assert env.step(np.zeros(12))[3]                          # truncated after 2 steps
    with pytest.raises(gymnasium.error.ResetNeeded, match="reset"):
        env.step(np.zeros(12))


def test_max_episode_steps_is_the_recipes_episode():
    assert gymnasium.make(ENV_ID, robot="default-biped").spec.max_episode_steps == 800        # 16 s at 50 Hz
    assert gymnasium.make(ENV_ID, robot="default-biped", recipe="clock").spec.max_episode_steps == 300   # 6 s


def test_a_step_reward_under_the_recipes_minimum_ends_the_episode(tmp_path):
    env = _env(write_recipe(tmp_path, CALM.replace("end_on_fall: true", "end_on_fall: true, min_reward: 5.0")))
    env.reset(seed=0)
    _, reward, terminated, truncated, _ = env.step(np.zeros(12))
    assert reward < 5.0 and terminated and not truncated


def test_the_clock_recipe_gives_the_policy_its_clock(tmp_path):
    env = _env("clock")
    obs, _ = env.reset(seed=4)
    phase = env._plan.clock_phase
    assert env.observation_space.shape == (51,)              # 45 + swing ratios, shifts, sin and cos
    np.testing.assert_allclose(obs[45:49], [0.5, 0.5, 0.0, 0.5])
    np.testing.assert_allclose(obs[49:], [math.sin(2 * math.pi * phase), math.cos(2 * math.pi * phase)], atol=1e-7)
    obs, *_ = env.step(np.zeros(12))
    later = phase + 0.02 / 0.7
    np.testing.assert_allclose(obs[49:], [math.sin(2 * math.pi * later), math.cos(2 * math.pi * later)], atol=1e-6)
    spec = env.controller_spec_template()
    assert spec["gait"] == {"frequency_hz": 1 / 0.7, "stop_when_standing": False, "zero_command_when_stopped": False}
