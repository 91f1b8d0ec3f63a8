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


def test_command_phases_by_hand():
    from sawbench.train.vecenv import PHASES, command_phase

    commands = [[0, 0, 0], [0, 0, 0.3], [0.4, 0, 0], [0, -0.2, 0], [0.5, 0.1, -0.2], [-0.0, 0.0, 0.0]]
    assert [PHASES[k] for k in command_phase(commands)] == ["standing", "turning", "walking", "walking",
                                                             "walking", "standing"]
    assert command_phase([[0.0, 0.0, 0.1]]).shape == (1,)


def test_the_terms_are_summed_per_command_phase_as_single_environments_give_them(tmp_path):
    # a second computation: each robot as its own SaW-v0 (the same seeds and actions), its step
    # infos' commands put into phases by hand; short command windows and episodes, and large
    # actions, so that every phase, falls and time limits all occur
    import sys
    from pathlib import Path

    import sawbench.envs  # noqa: F401
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "envs"))
    from recipes import WALK, write_recipe

    recipe = write_recipe(tmp_path, WALK.replace("window_steps: [40, 100]", "window_steps: [8, 15]"), 1.2)
    n, steps = 3, 130
    venv = make_vec_env("sawbench/SaW-v0", n, {"robot": "default-biped", "recipe": str(recipe)})
    venv.seed(5)
    venv.reset()
    singles = [gymnasium.make("sawbench/SaW-v0", robot="default-biped", recipe=str(recipe)) for _ in range(n)]
    for i, env in enumerate(singles):
        env.reset(seed=5 + i)
    actions = np.random.default_rng(1).uniform(-1, 1, (steps, n, 12)).astype(np.float32)
    sums = {p: {} for p in ("standing", "turning", "walking")}
    counts = dict.fromkeys(sums, 0)
    ends = 0
    for a in actions:
        venv.step(a)
        for i, env in enumerate(singles):
            _, _, term, trunc, info = env.step(a[i])
            cx, cy, cyaw = info["command"]
            phase = "standing" if cx == cy == cyaw == 0 else "turning" if cx == cy == 0 else "walking"
            counts[phase] += 1
            for name, value in info["reward_terms"].items():
                sums[phase][name] = sums[phase].get(name, 0.0) + value
            if term or trunc:
                ends += 1
                env.reset()
    phases = venv.take_phases()
    assert ends >= n and all(counts.values()), (ends, counts)
    assert {p: s for p, (_, s) in phases.items()} == counts
    for p, (got, _) in phases.items():
        assert set(got) == set(sums[p])
        for name, value in sums[p].items():
            assert got[name] == pytest.approx(value, rel=1e-9, abs=1e-9), (p, name)
    totals, robot_steps = venv.take_terms()
    assert robot_steps == n * steps
    for name, value in totals.items():
        assert value == pytest.approx(sum(sums[p].get(name, 0.0) for p in sums), rel=1e-9)
    assert venv.take_phases() == {}       # taken: nothing since
    venv.close()
