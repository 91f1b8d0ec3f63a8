"""The vector environment: gymnasium.make_vec, each sub-environment an independent SaW-v0."""
from __future__ import annotations

import gymnasium
import numpy as np

import sawbench.envs  # noqa: F401


def test_sync_vector_env_equals_single_envs():
    vec = gymnasium.make_vec("sawbench/SaW-v0", num_envs=4, vectorization_mode="sync", robot="default-biped")
    obs, info = vec.reset(seed=7)
    assert obs.shape == (4, 45) and vec.action_space.shape == (4, 12)
    actions = np.random.default_rng(0).uniform(-1, 1, (5, 4, 12)).astype(np.float32)
    rewards = []
    for a in actions:
        _, r, terminated, truncated, info = vec.step(a)
        rewards.append(r)
        assert "reward_terms" in info and info["reward_terms"]["torque"].shape == (4,)
    singles = []
    for i in range(4):                   # env i of the vector was reset with seed 7 + i
        env = gymnasium.make("sawbench/SaW-v0", robot="default-biped").unwrapped
        first, _ = env.reset(seed=7 + i)
        np.testing.assert_array_equal(first, obs[i])
        singles.append([env.step(a[i])[1] for a in actions])
    np.testing.assert_array_equal(np.array(rewards).T, np.array(singles))
    vec.close()


def test_async_vector_env_steps():
    vec = gymnasium.make_vec("sawbench/SaW-v0", num_envs=2, vectorization_mode="async", robot="default-biped",
                             vector_kwargs={"context": "fork"})
    try:
        obs, _ = vec.reset(seed=1)
        assert obs.shape == (2, 45)
        obs, reward, terminated, truncated, info = vec.step(np.zeros((2, 12), np.float32))
        assert reward.shape == (2,) and np.all(reward > 0)
        assert set(info["reward_terms"]) >= {"feet_airtime", "torque"}
    finally:
        vec.close()


def _compare(mode, recipe, steps=40):
    kwargs = {"robot": "default-biped", "recipe": recipe}
    batched = gymnasium.make_vec("sawbench/SaW-v0", num_envs=3, vectorization_mode="vector_entry_point",
                                 autoreset_mode=mode, **kwargs)
    plain = gymnasium.make_vec("sawbench/SaW-v0", num_envs=3, vectorization_mode="sync",
                               vector_kwargs={"autoreset_mode": mode}, **kwargs)
    assert type(batched).__name__ == "SaWVectorEnv" and type(plain).__name__ == "SyncVectorEnv"
    a, b = batched.reset(seed=4), plain.reset(seed=4)
    np.testing.assert_array_equal(a[0], b[0])
    actions = np.random.default_rng(2).uniform(-1, 1, (steps, 3, 12)).astype(np.float32)
    ends = 0
    for act in actions:
        x, y = batched.step(act), plain.step(act)
        np.testing.assert_array_equal(x[0], y[0])
        np.testing.assert_allclose(x[1], y[1], rtol=1e-12, atol=0)
        np.testing.assert_array_equal(x[2], y[2])
        np.testing.assert_array_equal(x[3], y[3])
        assert set(x[4]) == set(y[4])
        if "reward_terms" in y[4]:
            np.testing.assert_array_equal(x[4]["_reward_terms"], y[4]["_reward_terms"])
            for name in ("torque", "feet_airtime", "yaw_orientation"):
                np.testing.assert_allclose(x[4]["reward_terms"][name], y[4]["reward_terms"][name], rtol=1e-12, atol=0)
        if "final_obs" in y[4]:
            for i in np.flatnonzero(y[4]["_final_obs"]):
                np.testing.assert_array_equal(x[4]["final_obs"][i], y[4]["final_obs"][i])
        ends += int(np.sum(x[2] | x[3]))
    return ends


def test_batched_vector_env_equals_gymnasiums_sync_vector_env(tmp_path):
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from recipes import SHOVE, write_recipe
    from gymnasium.vector import AutoresetMode
    short = write_recipe(tmp_path, duration_s=0.3, name="short.yaml")        # truncated every 15 steps
    shoved = write_recipe(tmp_path, SHOVE, duration_s=16.0, name="shove.yaml")  # falls within a second
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        assert _compare(mode, short) >= 6
        assert _compare(mode, shoved, steps=80) >= 3
    _compare(AutoresetMode.NEXT_STEP, "sc_pp", steps=20)          # pushes and randomized domains
