"""The exported actor checked against the trained model before a run counts as finished.

Observations from the environment (the first environment of the vector, the policy acting)
go through ``model.predict(..., deterministic=True)`` with its state carried, and through
``policy.onnx`` as ``simulate`` runs it (the generic adapter's
:class:`~sawbench.sim.adapters.network.NetworkRunner`, ``h``/``c`` fed back); the actions must agree.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import SawbenchError
from .export import HIDDEN_STATE, hidden_shape, normalize_for_predict

#: Largest difference between the ONNX and the PyTorch action accepted.
TOLERANCE = 1e-5


def exported_actor(path: Path, shape: list[int]):
    """``policy.onnx`` run as ``simulate`` runs it: the generic adapter's network runner, with the
    export's hidden and cell states (``shape`` each) zeroed at :meth:`reset` and fed back."""
    from ..sim.adapters.network import NetworkRunner, RecurrentSpec

    recurrent = RecurrentSpec(reset="hidden_state", hidden_state=[
        {"input": i, "output": o, "shape": list(shape)} for i, o in HIDDEN_STATE])
    return NetworkRunner(Path(path), "onnx", recurrent)


def max_action_difference(model, normalizer, path: Path, observations: np.ndarray) -> float:
    """Largest |ONNX − predict| over a sequence of raw observations of one episode (states carried)."""
    runtime = exported_actor(path, hidden_shape(model))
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
