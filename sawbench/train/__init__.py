"""Training a recurrent PPO policy on the ``sawbench/SaW-v0`` environment (``sawbench train``).

- :func:`train_policy` (:mod:`~sawbench.train.run`): train, write checkpoints, the reward log
  and curve, the exported ONNX actor and a controller spec ``sawbench simulate`` loads;
- :class:`TrainConfig` (:mod:`~sawbench.train.config`): the hyper-parameters;
- :mod:`~sawbench.train.vecenv`: a Gymnasium vector env seen as a Stable-Baselines3 ``VecEnv``;
- :mod:`~sawbench.train.ppo`: the RecurrentPPO model and its callbacks;
- :mod:`~sawbench.train.export`: the deterministic LSTM actor to ONNX;
- :mod:`~sawbench.train.spec`: the controller spec YAML;
- :mod:`~sawbench.train.curve`: the reward curve PNG.

Torch, Stable-Baselines3 and sb3-contrib are optional (``pip install 'sawbench[train]'``):
importing this package needs none of them; :func:`require_training_extras` says what is missing.
docs/train.md describes the command, the outputs and the choices.
"""
from __future__ import annotations

from .config import TrainConfig
from .extras import require_training_extras
from .run import TrainResult, train_policy

__all__ = ["TrainConfig", "TrainResult", "require_training_extras", "train_policy"]
