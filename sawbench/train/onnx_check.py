"""The exported actor checked against the trained model before a run counts as finished.

Observations from the environment (the first environment of the vector, the policy acting)
go through ``model.predict(..., deterministic=True)`` with its state carried, and through
``policy.onnx`` in ONNX Runtime with ``h``/``c`` fed back; the actions must agree.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import SawbenchError
from .export import ACTION_OUTPUT, HIDDEN_STATE, OBS_INPUT, hidden_shape, normalize_for_predict

#: Largest difference between the ONNX and the PyTorch action accepted.
TOLERANCE = 1e-5


class OnnxActor:
    """ONNX Runtime on one observation at a time, carrying the LSTM states like the generic adapter."""

    def __init__(self, path: Path, shape: list[int]):
        import onnxruntime

        opts = onnxruntime.SessionOptions()
        opts.intra_op_num_threads = 1
        self.runtime = onnxruntime.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        self.shape = shape
        self.reset()

    def reset(self) -> None:
        """Zero the hidden and cell states (a new episode)."""
        self.states = [np.zeros(self.shape, np.float32) for _ in HIDDEN_STATE]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        feed = {OBS_INPUT: np.asarray(obs, np.float32).reshape(1, -1)}
        feed.update({i: s for (i, _), s in zip(HIDDEN_STATE, self.states)})
        out = self.runtime.run([ACTION_OUTPUT] + [o for _, o in HIDDEN_STATE], feed)
        self.states = list(out[1:])
        return np.asarray(out[0]).reshape(-1)


def max_action_difference(model, normalizer, path: Path, observations: np.ndarray) -> float:
    """Largest |ONNX − predict| over a sequence of raw observations of one episode (states carried)."""
    runtime = OnnxActor(path, hidden_shape(model))
    state = None
    worst = 0.0
    for t, obs in enumerate(observations):
        x = normalize_for_predict(normalizer, obs[None, :])
        expected, state = model.predict(x, state=state, episode_start=np.array([t == 0]), deterministic=True)
        worst = max(worst, float(np.max(np.abs(runtime(obs) - expected.reshape(-1)))))
    return worst


def rollout_observations(model, normalizer, venv, n: int = 32) -> np.ndarray:
    """Raw observations of the first environment over ``n`` steps with the deterministic policy acting."""
    obs = venv.reset()
    state, start, seen = None, np.ones(venv.num_envs, bool), []
    for _ in range(n):
        seen.append(np.array(obs[0], dtype=np.float64))
        action, state = model.predict(normalize_for_predict(normalizer, obs), state=state, episode_start=start,
                                      deterministic=True)
        obs, _, done, _ = venv.step(action)
        if done[0]:
            break
        start = done
    return np.asarray(seen)


def check_exported_actor(model, normalizer, path: Path, venv) -> float:
    """Raise :class:`SawbenchError` when ``path`` and ``model`` disagree; return the largest difference."""
    diff = max_action_difference(model, normalizer, path, rollout_observations(model, normalizer, venv))
    if not diff <= TOLERANCE:
        raise SawbenchError(f"{path}: the exported actor differs from the trained model by {diff:.3g} "
                            f"(more than {TOLERANCE})")
    return diff
