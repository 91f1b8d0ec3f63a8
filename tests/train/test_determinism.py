"""The same seed gives the same run: the same reward log and the same exported policy."""
from __future__ import annotations

import csv

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")
pytest.importorskip("onnxruntime")

from sawbench.train import train_policy  # noqa: E402
from sawbench.train.onnx_check import exported_actor  # noqa: E402

TINY = {"n_envs": 1, "n_steps": 256, "batch_size": 128, "n_epochs": 1}


def _actions(path) -> np.ndarray:
    runtime = exported_actor(path, [2, 1, 64])
    obs = np.linspace(-1, 1, 45)
    return np.array([runtime(obs * k) for k in (0.1, 0.5, 1.0)])


def _learning(log) -> list[dict]:
    """The reward log without its wall-time columns (which differ from run to run)."""
    with log.open(newline="") as f:
        return [{k: v for k, v in row.items() if k not in TIMES} for row in csv.DictReader(f)]


TIMES = ("elapsed_s", "env_s", "policy_s", "update_s")


@pytest.mark.slow
def test_a_seed_repeats_the_run_and_another_seed_does_not(tmp_path):
    a = train_policy("default-biped", "sc", 512, tmp_path / "a", seed=4, **TINY)
    b = train_policy("default-biped", "sc", 512, tmp_path / "b", seed=4, **TINY)
    c = train_policy("default-biped", "sc", 512, tmp_path / "c", seed=5, **TINY)
    assert _learning(a.reward_log) == _learning(b.reward_log)
    np.testing.assert_array_equal(_actions(a.policy), _actions(b.policy))
    assert _learning(a.reward_log) != _learning(c.reward_log)
    assert not np.allclose(_actions(a.policy), _actions(c.policy))
