"""The Gymnasium vector env seen by Stable-Baselines3: episode ends, returns, terms, seeds."""
from __future__ import annotations

import gymnasium
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from sawbench.train.vecenv import flat_terms, make_vec_env, split_info  # noqa: E402


def _actions(t: int, n: int) -> np.ndarray:
    return np.array([[np.sin(0.1 * t + i)] for i in range(n)], dtype=np.float32)


def test_an_episode_end_returns_the_next_start_and_keeps_the_last_observation():
    # a second computation: each Pendulum stepped alone with the same seeds and actions
    n = 2
    venv = make_vec_env("Pendulum-v1", n, {})
    venv.seed(7)
    obs = venv.reset()
    singles = [gymnasium.make("Pendulum-v1") for _ in range(n)]
    ref = [env.reset(seed=7 + i)[0] for i, env in enumerate(singles)]
    np.testing.assert_allclose(obs, np.array(ref), rtol=0, atol=1e-6)
    returns = np.zeros(n)
    last = [None] * n
    for t in range(200):           # Pendulum's time limit is 200 steps
        actions = _actions(t, n)
        obs, rewards, dones, infos = venv.step(actions)
        for i, env in enumerate(singles):
            last[i], r, term, trunc, _ = env.step(actions[i])
            returns[i] += r
            assert rewards[i] == pytest.approx(r, abs=1e-4)
        if t < 199:
            assert not dones.any()
    assert dones.all()
    for i in range(n):
        assert infos[i]["TimeLimit.truncated"] is True      # cut by time: PPO bootstraps
        np.testing.assert_allclose(infos[i]["terminal_observation"], last[i], rtol=0, atol=1e-5)
        assert infos[i]["episode"]["l"] == 200
        assert infos[i]["episode"]["r"] == pytest.approx(returns[i], rel=1e-6)
    # the returned observation is the next episode's first one, not the last of this one
    assert not np.allclose(obs[-1], infos[-1]["terminal_observation"])
    venv.close()


def test_vector_infos_split_per_environment_with_their_masks():
    info = {"reward_terms": {"a": np.array([1.0, 2.0]), "_a": np.array([True, True]),
                             "b": np.array([0.0, 5.0]), "_b": np.array([False, True])},
            "_reward_terms": np.array([True, True]), "x": np.array([3, 4]), "_x": np.array([True, False])}
    assert split_info(info, 0) == {"reward_terms": {"a": 1.0}, "x": 3}
    assert split_info(info, 1) == {"reward_terms": {"a": 2.0, "b": 5.0}}


def test_terms_flatten_to_floats():
    assert flat_terms({"a": np.float32(0.5), "raw": {"b": 2}, "label": "text"}) == {"a": 0.5, "raw.b": 2.0}
    assert flat_terms(None) == {}
