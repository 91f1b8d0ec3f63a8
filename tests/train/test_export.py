"""The exported ONNX actor computes ``model.predict(..., deterministic=True)``, memory included."""
from __future__ import annotations

import gymnasium
import numpy as np
import pytest

pytest.importorskip("sb3_contrib")
ort = pytest.importorskip("onnxruntime")

from sawbench.train.config import TrainConfig  # noqa: E402
from sawbench.train.export import export_actor, hidden_shape  # noqa: E402
from sawbench.train.onnx_check import check_exported_actor  # noqa: E402
from sawbench.train.ppo import build_model  # noqa: E402
from sawbench.train.vecenv import make_vec_env  # noqa: E402


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A RecurrentPPO trained briefly on Pendulum (weights and normaliser moved off their start)."""
    import torch

    torch.set_num_threads(1)
    config = TrainConfig.build(steps=512, n_envs=2, n_steps=128, batch_size=64, n_epochs=2, lstm_hidden_size=16)
    venv = make_vec_env("Pendulum-v1", 2, {})
    model, stepped = build_model(venv, config)
    model.learn(config.steps)
    path = tmp_path_factory.mktemp("export") / "policy.onnx"
    export_actor(model, path, stepped)
    return model, stepped, path, venv


def _observations(n: int, seed: int) -> np.ndarray:
    env = gymnasium.make("Pendulum-v1")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    seen = []
    for _ in range(n):
        seen.append(obs)
        obs, *_ = env.step(rng.uniform(-2, 2, size=1).astype(np.float32))
    return np.array(seen, dtype=np.float32)


def _onnx_actions(path, observations, shape, starts) -> np.ndarray:
    runtime = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    h = c = None
    out = []
    for obs, start in zip(observations, starts):
        if start:
            h, c = np.zeros(shape, np.float32), np.zeros(shape, np.float32)
        action, h, c = runtime.run(["action", "h_out", "c_out"], {"obs": obs[None, :], "h_in": h, "c_in": c})
        out.append(action[0])
    return np.array(out)


def _predict_actions(model, normalizer, observations, starts) -> np.ndarray:
    state, out = None, []
    for obs, start in zip(observations, starts):
        action, state = model.predict(normalizer.normalize_obs(obs[None, :]), state=state,
                                      episode_start=np.array([start]), deterministic=True)
        out.append(action[0])
    return np.array(out)


def test_onnx_equals_predict_over_a_sequence_with_the_state_carried_and_reset(trained):
    model, normalizer, path, _ = trained
    observations = np.concatenate([_observations(25, 1), _observations(15, 2)])
    starts = np.zeros(len(observations), bool)
    starts[[0, 25]] = True   # a second episode starts at step 25: both sides clear the memory
    onnx = _onnx_actions(path, observations, hidden_shape(model), starts)
    expected = _predict_actions(model, normalizer, observations, starts)
    np.testing.assert_allclose(onnx, expected, rtol=0, atol=1e-5)


def test_the_memory_matters_so_the_comparison_can_fail(trained):
    # the same observations with the state zeroed at every step give other actions
    model, normalizer, path, _ = trained
    observations = _observations(20, 3)
    carried = _predict_actions(model, normalizer, observations, np.r_[True, np.zeros(19, bool)])
    forgetful = _onnx_actions(path, observations, hidden_shape(model), np.ones(20, bool))
    assert np.max(np.abs(carried - forgetful)) > 1e-3


def test_the_normaliser_is_inside_the_graph(trained):
    model, normalizer, path, _ = trained
    observations = _observations(10, 4)
    starts = np.r_[True, np.zeros(9, bool)]
    raw_predict = []
    state = None
    for obs, start in zip(observations, starts):
        action, state = model.predict(obs[None, :], state=state, episode_start=np.array([start]), deterministic=True)
        raw_predict.append(action[0])
    onnx = _onnx_actions(path, observations, hidden_shape(model), starts)
    assert np.max(np.abs(onnx - np.array(raw_predict))) > 1e-4          # raw input is not what the policy saw
    np.testing.assert_allclose(onnx, _predict_actions(model, normalizer, observations, starts), atol=1e-5)


def test_the_graph_has_the_names_and_shapes_the_spec_declares(trained):
    model, _, path, _ = trained
    runtime = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    inputs = {i.name: i.shape for i in runtime.get_inputs()}
    assert inputs == {"obs": [1, 3], "h_in": [2, 1, 16], "c_in": [2, 1, 16]}
    assert [o.name for o in runtime.get_outputs()] == ["action", "h_out", "c_out"]


def test_the_run_check_passes_for_a_faithful_export_and_fails_for_another_model(trained, tmp_path):
    model, normalizer, path, venv = trained
    assert check_exported_actor(model, normalizer, path, venv) <= 1e-5
    from sawbench.errors import SawbenchError

    other, _ = build_model(make_vec_env("Pendulum-v1", 2, {}), TrainConfig.build(
        steps=256, n_envs=2, n_steps=128, batch_size=64, lstm_hidden_size=16, seed=5))
    wrong = export_actor(other, tmp_path / "other.onnx", normalizer)
    with pytest.raises(SawbenchError, match="differs from the trained model"):
        check_exported_actor(model, normalizer, wrong, venv)
