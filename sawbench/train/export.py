"""The deterministic action of a RecurrentPPO LSTM actor, exported to ONNX with its memory.

The exported graph computes, for one observation and the actor LSTM's hidden and cell
states, what ``model.predict(obs, state, episode_start, deterministic=True)`` returns: the
observation normalised as during training (when it was), the actor LSTM, the actor's layers
after it and the action mean of the Gaussian, clipped to the action space. Inputs
``obs`` [1, n_obs], ``h_in`` and ``c_in`` [layers, 1, units]; outputs ``action`` [1, n_act],
``h_out``, ``c_out``. The critic is not exported. The controller spec feeds the states back
(:data:`HIDDEN_STATE`) and zeroes them at the start of every trial, as ``predict`` does
with ``episode_start``.
"""
from __future__ import annotations

import warnings
from pathlib import Path
from typing import Optional

import numpy as np

#: ONNX input/output names of the memory, as the controller spec's ``recurrent.hidden_state`` lists them.
HIDDEN_STATE = (("h_in", "h_out"), ("c_in", "c_out"))
OBS_INPUT, ACTION_OUTPUT = "obs", "action"
#: ONNX opset of the exported file (ONNX Runtime >= 1.17 runs it).
OPSET = 17


def hidden_shape(model) -> list[int]:
    """[layers, 1, units] of the actor LSTM's hidden (and cell) state."""
    return [int(d) for d in model.policy.lstm_hidden_state_shape]


def _actor_module(model, normalizer):
    import torch

    policy = model.policy

    class Actor(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.features = policy.pi_features_extractor
            self.lstm = policy.lstm_actor
            self.latent = policy.mlp_extractor.policy_net
            self.action_net = policy.action_net
            space = policy.action_space
            self.register_buffer("low", torch.as_tensor(np.asarray(space.low, np.float32)))
            self.register_buffer("high", torch.as_tensor(np.asarray(space.high, np.float32)))
            self.normalize = normalizer is not None and normalizer.norm_obs
            if self.normalize:
                rms = normalizer.obs_rms
                self.register_buffer("mean", torch.as_tensor(np.asarray(rms.mean, np.float32)))
                self.register_buffer("std", torch.as_tensor(np.sqrt(rms.var + normalizer.epsilon).astype(np.float32)))
                self.clip = float(normalizer.clip_obs)

        def forward(self, obs, h, c):
            x = obs
            if self.normalize:
                x = torch.clamp((x - self.mean) / self.std, -self.clip, self.clip)
            features = self.features(x)
            out, (h_out, c_out) = self.lstm(features.unsqueeze(0), (h, c))
            mean = self.action_net(self.latent(out.squeeze(0)))
            return torch.maximum(torch.minimum(mean, self.high), self.low), h_out, c_out

    return Actor().eval()


def export_actor(model, path: Path, normalizer: Optional[object] = None) -> Path:
    """Write the deterministic actor of ``model`` (a RecurrentPPO) to ``path`` as ONNX.

    ``normalizer`` is the run's ``VecNormalize`` (its observation statistics go into the
    graph) or None. Returns ``path``.
    """
    import torch

    actor = _actor_module(model, normalizer)
    n_obs = int(np.prod(model.observation_space.shape))
    shape = hidden_shape(model)
    example = (torch.zeros(1, n_obs), torch.zeros(*shape), torch.zeros(*shape))
    names_in = [OBS_INPUT] + [i for i, _ in HIDDEN_STATE]
    names_out = [ACTION_OUTPUT] + [o for _, o in HIDDEN_STATE]
    with warnings.catch_warnings():
        # the TorchScript-based exporter: the torch.export-based one needs onnxscript, not a dependency
        warnings.simplefilter("ignore")
        with torch.no_grad():
            torch.onnx.export(actor, example, str(path), input_names=names_in, output_names=names_out,
                              opset_version=OPSET, dynamo=False)
    return path


def normalize_for_predict(normalizer, obs: np.ndarray) -> np.ndarray:
    """The observation ``model.predict`` gets during training: normalised by ``normalizer`` if given."""
    return obs if normalizer is None or not normalizer.norm_obs else normalizer.normalize_obs(obs)
