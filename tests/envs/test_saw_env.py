"""sawbench/SaW-v0 on the default biped: registration, Gymnasium's checker, episodes, reward."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

sys.path.insert(0, str(Path(__file__).resolve().parent))
import sawbench.envs  # noqa: E402,F401  (registers the environment)
from recipes import SHOVE, WALK, write_recipe  # noqa: E402
from sawbench.reward import paper_reward_spec  # noqa: E402

ENV_ID = "sawbench/SaW-v0"


@pytest.fixture(scope="module")
def biped(tmp_path_factory):
    # no randomization and no noise: the numbers below are checked by hand
    recipe = write_recipe(tmp_path_factory.mktemp("recipe"), WALK, duration_s=16.0, name="walk.yaml")
    return gymnasium.make(ENV_ID, robot="default-biped", recipe=recipe)


def test_registered_and_made_by_module_prefixed_id():
    assert ENV_ID in gymnasium.registry
    env = gymnasium.make("sawbench.envs:" + ENV_ID, robot="default-biped")
    assert env.unwrapped.robot.profile.name == "default_biped"


def test_gymnasium_checker_passes(biped):
    check_env(biped.unwrapped, skip_render_check=True)


def test_spaces_and_first_observation(biped):
    env = biped.unwrapped
    # 3 gravity + 3 angular velocity + 3 command + 12 positions + 12 velocities + 12 last actions
    assert env.observation_space.shape == (45,)
    assert env.action_space.shape == (12,)
    assert env.action_space.low.min() == -1 and env.action_space.high.max() == 1
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    np.testing.assert_allclose(obs[:3], [0, 0, -1], atol=1e-12)      # upright at reset
    np.testing.assert_array_equal(obs[9:21], 0)                        # standing pose = default pose
    np.testing.assert_array_equal(obs[33:], 0)                         # no action yet
    assert env.max_steps == 800 and env.decimation == 20              # 16 s at 50 Hz, 1 kHz physics


def test_reward_is_the_weighted_sum_of_the_terms(biped):
    env = biped.unwrapped
    weights = {name: term.weight for name, term in paper_reward_spec().used_terms().items()}
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    prev = None
    for _ in range(15):
        action = rng.uniform(-0.3, 0.3, 12)
        _, reward, terminated, _, info = env.step(action)
        terms, raw = info["reward_terms"], info["reward_terms_raw"]
        assert set(terms) == set(weights)
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
        for name, w in weights.items():
            assert terms[name] == pytest.approx(w * raw[name], abs=1e-15)
        d, base = env.robot.data, env.robot.base_id
        # base height against the standing keyframe's 0.96 m, by hand
        assert raw["base_height"] == pytest.approx(math.exp(-20 * abs(d.xpos[base, 2] - 0.96)), rel=1e-12)
        # action difference over the setpoints: 0.5 rad per unit of action
        setpoints = 0.5 * action
        expected = 1.0 if prev is None else math.exp(-0.02 * np.abs(setpoints - prev).sum())
        assert raw["action_difference"] == pytest.approx(expected, rel=1e-12)
        prev = setpoints
        # torque: mean |τ| over the ctrlrange limits of biped.xml
        limits = np.array([150, 80, 200, 250, 120, 60] * 2, dtype=float)
        tau = env.robot.drive.torque_nm
        assert raw["torque"] == pytest.approx(math.exp(-0.02 * np.mean(np.abs(tau) / limits)), rel=1e-12)
        assert raw["arm"] == 1.0                                        # no arms
        if terminated:
            break


def _fallen(env) -> bool:
    """The profile's criteria (0.55 m, 50°, non-foot floor contact), from MuJoCo's data."""
    m, d, base = env.robot.model, env.robot.data, env.robot.base_id
    if d.xpos[base, 2] < 0.55 or math.degrees(math.acos(min(1.0, d.xmat[base, 8]))) > 50:
        return True
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    feet = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in ("left_foot", "right_foot")}
    for i in range(d.ncon):
        c = d.contact[i]
        if c.dist <= 0 and floor in (c.geom1, c.geom2):
            other = c.geom2 if c.geom1 == floor else c.geom1
            if m.geom_bodyid[other] not in feet:
                return True
    return False


def test_a_fall_terminates_the_episode(tmp_path):
    env = gymnasium.make(ENV_ID, robot="default-biped", recipe=write_recipe(tmp_path, SHOVE, 16.0)).unwrapped
    env.reset(seed=0)
    for k in range(800):
        was_fallen = _fallen(env)
        _, _, terminated, truncated, info = env.step(np.zeros(12))
        assert not was_fallen, "the episode went on after a fall"
        if terminated:
            break
    assert terminated and not truncated and k < 200
    assert _fallen(env) and info["fall_reason"]


def test_the_episode_is_truncated_at_the_recipe_end(tmp_path):
    env = gymnasium.make(ENV_ID, robot="default-biped", recipe=write_recipe(tmp_path, duration_s=0.2)).unwrapped
    env.reset(seed=0)
    flags = [env.step(np.zeros(12))[2:4] for _ in range(10)]
    assert flags == [(False, False)] * 9 + [(False, True)]            # 0.2 s = 10 steps of 20 ms
    assert env.robot.data.time == pytest.approx(0.2)


def _episode(env, seed, steps=60):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(99)
    out = [obs]
    rewards = []
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 12))
        out.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return info["domain"], np.array(out), np.array(rewards)


def test_same_seed_same_episode_and_no_compounding():
    a = gymnasium.make(ENV_ID, robot="default-biped", recipe="sc_pp").unwrapped
    b = gymnasium.make(ENV_ID, robot="default-biped", recipe="sc_pp").unwrapped
    first = _episode(a, 11)
    _episode(a, 12)                      # another randomized episode in between
    again = _episode(a, 11)
    other = _episode(b, 11)
    for x in (again, other):
        assert x[0] == first[0]
        np.testing.assert_array_equal(x[1], first[1])
        np.testing.assert_array_equal(x[2], first[2])
    different = _episode(b, 12)
    assert different[0] != first[0]


def test_constructor_seed_seeds_the_first_reset():
    a = gymnasium.make(ENV_ID, robot="default-biped", seed=5).unwrapped
    b = gymnasium.make(ENV_ID, robot="default-biped").unwrapped
    assert a.reset()[1]["domain"] == b.reset(seed=5)[1]["domain"]


def test_spec_template_describes_the_env(biped):
    spec = biped.unwrapped.controller_spec_template()
    assert spec["kind"] == "policy" and "policy" not in spec
    assert spec["decimation"] == 20
    assert spec["action"] == {"scale": 0.5, "clip": 1.0}
    # derived gains: the ctrlrange limit at 0.5 rad, kd = 0.05 kp
    assert spec["gains"]["kp"] == [300, 160, 400, 500, 240, 120] * 2
    assert spec["gains"]["kd"] == pytest.approx([15, 8, 20, 25, 12, 6] * 2)
    spec["joints"].append("x")           # a copy: the env keeps its own
    assert "x" not in biped.unwrapped.controller_spec_template()["joints"]


@pytest.mark.filterwarnings("ignore:.*render_mode")
def test_bad_arguments_are_refused(tmp_path):
    from sawbench.errors import LookupFailed, ValidationError
    with pytest.raises(LookupFailed):
        gymnasium.make(ENV_ID, robot="default-biped", recipe="nope")
    bad = tmp_path / "r.yaml"
    bad.write_text("kind: recipe\nname: x\n")
    with pytest.raises(ValidationError, match="r.yaml"):
        gymnasium.make(ENV_ID, robot="default-biped", recipe=bad)
    with pytest.raises(ValueError, match="render"):
        gymnasium.make(ENV_ID, robot="default-biped", render_mode="human")


def test_a_simulation_failure_ends_the_episode_with_no_reward(biped):
    env = biped.unwrapped
    env.reset(seed=0)
    action = np.zeros(12)
    action[3] = np.nan
    obs, reward, terminated, truncated, info = env.step(action)
    assert terminated and not truncated and reward == 0.0
    assert "non-finite" in info["numerical_failure"]
    assert set(info["reward_terms"]) == set(paper_reward_spec().used_terms()) and not any(info["reward_terms"].values())
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)


def test_a_reward_spec_of_ones_own(tmp_path):
    # a variant that keeps only the torque term, weight 2: the reward is twice that term
    spec = tmp_path / "torque_only.yaml"
    spec.write_text("schema_version: 1\nkind: reward\nname: torque_only\nterms:\n  torque: {weight: 2.0, scale: 0.02}\n")
    env = gymnasium.make(ENV_ID, robot="default-biped", reward=spec, recipe=write_recipe(tmp_path)).unwrapped
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.full(12, 0.2))
    assert list(info["reward_terms"]) == ["torque"]
    limits = np.array([150, 80, 200, 250, 120, 60] * 2, dtype=float)
    expected = math.exp(-0.02 * np.mean(np.abs(env.robot.drive.torque_nm) / limits))
    assert reward == pytest.approx(2 * expected, rel=1e-12)
    assert env.unwrapped.reward_spec.name == "torque_only"


def test_gymnasium_missing_is_a_clear_error(monkeypatch):
    import builtins

    from sawbench.envs.registration import register_envs
    from sawbench.errors import NotAvailable
    real = builtins.__import__

    def no_gymnasium(name, *args, **kwargs):
        if name == "gymnasium":
            raise ImportError("no gymnasium")
        return real(name, *args, **kwargs)
    monkeypatch.setattr(builtins, "__import__", no_gymnasium)
    with pytest.raises(NotAvailable, match=r"sawbench\[gym\]"):
        register_envs()
