"""Training options: defaults from the paper's network, checks that name the option."""
from __future__ import annotations

import pytest

from sawbench.errors import ValidationError
from sawbench.train.config import TrainConfig


def test_the_network_is_the_papers_two_layer_64_unit_lstm():
    kwargs = TrainConfig(steps=10).policy_kwargs()
    assert (kwargs["lstm_hidden_size"], kwargs["n_lstm_layers"]) == (64, 2)
    assert kwargs["net_arch"] == {"pi": [], "vf": []}   # the action mean is a linear layer on the LSTM


def test_a_minibatch_larger_than_a_rollout_is_refused_naming_both():
    with pytest.raises(ValidationError) as err:
        TrainConfig.build(steps=100, n_envs=2, n_steps=64, batch_size=256)
    assert "batch_size (--batch-size) 256" in str(err.value) and "(--envs) 2 = 128" in str(err.value)


def test_bad_values_name_the_option():
    with pytest.raises(ValidationError) as err:
        TrainConfig.build(steps=0, n_envs=4)
    assert "steps (--steps): Input should be greater than or equal to 1" in str(err.value)
    with pytest.raises(ValidationError) as err:
        TrainConfig.build(steps=10, n_steps=1)
    assert "n_steps (--rollout-steps)" in str(err.value)


def test_none_means_the_default():
    assert TrainConfig.build(steps=5, n_steps=None).n_steps == TrainConfig(steps=5).n_steps


@pytest.mark.parametrize("steps, n_envs, n_steps, expected", [
    (100_000, 4, 256, 10 * 1024),   # 98 rollouts of 1024 steps; a tenth is 9.8 -> 10 rollouts
    (4096, 2, 256, 512),            # 8 rollouts of 512 steps; a tenth is 0.8 -> every rollout
    (1000, 4, 256, 1024),           # a run shorter than one rollout: one rollout
])
def test_checkpoints_come_every_tenth_of_the_run_in_whole_rollouts(steps, n_envs, n_steps, expected):
    config = TrainConfig(steps=steps, n_envs=n_envs, n_steps=n_steps, batch_size=64)
    assert config.checkpoint_interval == expected


def test_an_explicit_checkpoint_interval_wins():
    assert TrainConfig(steps=1000, checkpoint_every=300).checkpoint_interval == 300
