"""SaW-v0 on the third-party robots (models from ../shared): Gymnasium's checker, layouts."""
from __future__ import annotations

import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sawbench.envs  # noqa: F401
from paths import SHARED
from sawbench.errors import ValidationError
from sawbench.sim.profile import load_profile
from sawbench.sim.specpaths import shipped_profiles

sys.path.insert(0, str(Path(__file__).resolve().parent))
from recipes import write_recipe  # noqa: E402

DATA_DIRS = {"SAWBENCH_DIGIT_DIR": SHARED / "third_party" / "roadrunner-digit",
             "SAWBENCH_T1_DIR": SHARED / "third_party" / "booster-t1"}

pytestmark = pytest.mark.shared


def _needs_model(monkeypatch, robot: str) -> None:
    for var, folder in DATA_DIRS.items():
        if folder.is_dir():
            monkeypatch.setenv(var, str(folder))
    try:
        load_profile(shipped_profiles()[robot]).mjcf_path()
    except ValidationError:
        pytest.skip(f"the model of robot {robot!r} is not available")


# (actuators, observation size = 3 + 3 + 3 + 3 × actuators, decimation)
LAYOUT = {"digit": (20, 69, 40), "booster_t1": (12, 45, 10)}


@pytest.mark.parametrize("robot", sorted(LAYOUT))
def test_checker_and_layout(robot, monkeypatch):
    _needs_model(monkeypatch, robot)
    env = gymnasium.make("sawbench/SaW-v0", robot=robot, recipe="sc").unwrapped
    check_env(env, skip_render_check=True)
    n, size, decimation = LAYOUT[robot]
    assert env.action_space.shape == (n,) and env.observation_space.shape == (size,)
    assert env.decimation == decimation
    spec = env.controller_spec_template()
    assert spec["gains"]["kp"] == list(map(float, env.robot.profile.actuation.kp))


def test_digit_reads_its_imu_and_keeps_its_arms(monkeypatch, tmp_path):
    _needs_model(monkeypatch, "digit")
    env = gymnasium.make("sawbench/SaW-v0", robot="digit", recipe=write_recipe(tmp_path)).unwrapped   # no noise
    sources = {t["term"]: t.get("source") for t in env.controller_spec_template()["observation"]}
    # Digit's base has slide and ball joints, no free joint: the IMU's sensors
    assert sources["projected_gravity"] == "sensor:torso/base/imu-orientation"
    assert sources["base_ang_vel"] == "sensor:torso/base/imu-gyro"
    obs, _ = env.reset(seed=0)
    # gravity in the IMU site's frame (the site is turned against the base: gravity is along its −x)
    site = env.robot.data.site("torso/base/imu")
    np.testing.assert_allclose(obs[:3], site.xmat.reshape(3, 3).T @ [0, 0, -1], atol=1e-6)
    np.testing.assert_allclose(obs[:3], [-1, 0, 0], atol=0.02)
    # the arm term holds the 8 arm joints at the reset pose of the profile
    qpos = env.robot.standing_qpos()
    m = env.robot.model
    arms = [f"{s}-arm/{j}" for s in ("left", "right") for j in ("shoulder-roll", "shoulder-pitch", "shoulder-yaw", "elbow")]
    np.testing.assert_array_equal(env.reward_targets.arm_qpos_rad, [qpos[m.jnt_qposadr[m.joint(a).id]] for a in arms])
    # damping randomization leaves the PD damping (kd as joint damping) alone
    env = gymnasium.make("sawbench/SaW-v0", robot="digit", recipe="sc_pp").unwrapped
    m = env.robot.model
    kd = np.asarray(env.robot.profile.actuation.kd, dtype=float)
    for seed in (1, 2):
        env.reset(seed=seed)
        np.testing.assert_array_equal(m.dof_damping[env.robot.qvel_idx], kd)
    _, reward, _, _, info = env.step(np.zeros(20))
    assert reward == pytest.approx(sum(info["reward_terms"].values()))
