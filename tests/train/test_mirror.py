"""The mirror maps of the biped's observation and action, and the mirror loss in training."""
from __future__ import annotations

import csv

import gymnasium
import numpy as np
import pytest

import sawbench.envs  # noqa: F401
from sawbench.envs.mirror import counterpart, mirror_maps

pytest.importorskip("sb3_contrib")


def _maps(recipe="sc"):
    env = gymnasium.make("sawbench/SaW-v0", robot="default-biped", recipe=recipe).unwrapped
    return env, mirror_maps(env.robot, env.controller_spec_template())


def test_the_biped_mirrors_side_for_side_with_roll_and_yaw_negated():
    env, (obs_i, obs_s, act_i, act_s) = _maps()
    names = env.robot.joint_names()
    assert [names[i] for i in act_i] == [counterpart(n) for n in names]
    # biped.xml: roll about x and yaw about z flip under the mirror, pitch about y keeps its sign
    expected = [-1.0 if ("roll" in n or "yaw" in n) else 1.0 for n in names]
    np.testing.assert_array_equal(act_s, expected)
    np.testing.assert_array_equal(obs_s[:9], [1, -1, 1, -1, 1, -1, 1, -1, -1])   # gravity, ω, command
    x = np.random.default_rng(0).normal(size=obs_i.size)
    once = obs_s * x[obs_i]
    np.testing.assert_allclose(obs_s * once[obs_i], x)                             # mirroring twice: identity


def test_a_mirrored_standing_pose_is_the_standing_pose(tmp_path):
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "envs"))
    from recipes import write_recipe
    env, (obs_i, obs_s, _, _) = _maps(write_recipe(tmp_path))      # no noise, no randomization
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs_s * obs[obs_i], obs, atol=1e-6)   # the standing pose is symmetric


def test_the_clock_inputs_swap_sides_and_move_half_a_cycle():
    _, (obs_i, obs_s, _, _) = _maps("clock")
    np.testing.assert_array_equal(obs_i[45:], [46, 45, 48, 47, 49, 50])
    np.testing.assert_array_equal(obs_s[49:], [-1, -1])


def test_training_with_the_mirror_loss_logs_it(tmp_path):
    from sawbench.train import train_policy

    result = train_policy("default-biped", "sc", 256, tmp_path / "m", seed=1, n_envs=2, n_steps=64, batch_size=64,
                          n_epochs=1, mirror_coef=1.0)
    with (result.out / "sb3" / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    losses = [float(r["train/mirror_loss"]) for r in rows if r.get("train/mirror_loss")]
    assert losses and all(np.isfinite(losses)) and min(losses) > 0
