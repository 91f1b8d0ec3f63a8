"""The standard tooling on sawbench/SaW-v0 with default arguments: Gymnasium's and Stable-Baselines3's."""
from __future__ import annotations

import os
import subprocess
import sys

import gymnasium
import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

import sawbench.envs  # noqa: E402,F401


def test_sb3_make_vec_env_unmodified_and_a_recurrent_ppo_with_default_arguments():
    from sb3_contrib import RecurrentPPO
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("sawbench/SaW-v0", n_envs=2)        # passes render_mode="rgb_array"
    obs = venv.reset()
    assert obs.shape == (2, 45)
    assert venv.get_attr("spec")[0].max_episode_steps == 800
    model = RecurrentPPO("MlpLstmPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, device="cpu")
    model.learn(32)
    assert model.num_timesteps == 32
    venv.close()


def test_sb3_env_checker_and_gymnasium_make_vec_defaults():
    from stable_baselines3.common.env_checker import check_env

    check_env(gymnasium.make("sawbench/SaW-v0", robot="default-biped").unwrapped)
    vec = gymnasium.make_vec("sawbench/SaW-v0", num_envs=3)
    assert type(vec).__name__ == "SaWVectorEnv"
    obs, _ = vec.reset(seed=0)
    obs, reward, terminated, truncated, info = vec.step(np.zeros((3, 12), np.float32))
    assert obs.shape == (3, 45) and reward.shape == (3,) and info["reward_terms"]["torque"].shape == (3,)


RENDER = """
import gymnasium, numpy as np, sawbench.envs
env = gymnasium.make("sawbench/SaW-v0", render_mode="rgb_array", width=160, height=120)
env.reset(seed=0)
frame = env.render()
print(frame.shape, frame.dtype, int(frame.std() > 5))
"""


def test_rgb_array_frames_with_offscreen_opengl():
    done = subprocess.run([sys.executable, "-c", RENDER], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MUJOCO_GL": "egl"})
    if "RenderingUnavailable" in done.stderr or "EGL" in done.stderr and done.returncode:
        pytest.skip("no EGL on this machine")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "(120, 160, 3) uint8 1"


def test_without_offscreen_opengl_rendering_is_a_clear_error():
    done = subprocess.run([sys.executable, "-c", RENDER], capture_output=True, text=True, timeout=300,
                          env={k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")})
    assert done.returncode != 0 and "MUJOCO_GL=egl" in done.stderr
