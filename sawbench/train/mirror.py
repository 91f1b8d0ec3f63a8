"""RecurrentPPO with the paper's mirror loss as an option.

"We train the controller using the Proximal Policy Optimization (PPO) RL algorithm, which
is extended with a mirror loss, to encourage symmetry in policy behavior." The authors'
published policies used it (``mirror: 1`` in their experiment.info). With
``mirror_coef > 0`` and the environment's mirror maps set
(:func:`sawbench.envs.mirror.mirror_maps`), every update is followed by one pass over the
rollout's minibatches minimising ``mirror_coef · mean‖μ(s) − M_a μ(M_s s)‖²``: ``μ`` is the
actor's mean action, ``M_s`` and ``M_a`` the mirror of the observation (before the
training's observation normalisation, which is undone and redone around it) and of the
action. The mirrored sequences start from the recorded LSTM states of the originals (exact
at an episode's start, where the state is zero either way). The PPO update itself is
sb3-contrib's, unchanged; the loss is logged as ``train/mirror_loss``.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from sb3_contrib import RecurrentPPO


class MirrorRecurrentPPO(RecurrentPPO):
    """``RecurrentPPO`` plus the optional mirror loss (module docstring)."""

    mirror_coef: float = 0.0
    #: ``(obs_index, obs_sign, action_index, action_sign)``, or None (no mirror loss).
    mirror_maps: Optional[tuple] = None
    #: The ``VecNormalize`` whose observation statistics the buffer's observations carry, or None.
    mirror_normalizer = None

    def train(self) -> None:
        super().train()
        if self.mirror_coef > 0 and self.mirror_maps is not None:
            self._mirror_pass()

    def _mirror_pass(self) -> None:
        import torch

        obs_i, obs_s, act_i, act_s = (torch.as_tensor(np.asarray(x)) for x in self.mirror_maps)
        obs_s, act_s = obs_s.float(), act_s.float()
        norm = self.mirror_normalizer
        if norm is not None and norm.norm_obs:
            mean = torch.as_tensor(norm.obs_rms.mean, dtype=torch.float32)
            std = torch.as_tensor(np.sqrt(norm.obs_rms.var + norm.epsilon), dtype=torch.float32)
            clip = float(norm.clip_obs)
        else:
            mean = std = None
        losses = []
        self.policy.set_training_mode(True)
        for data in self.rollout_buffer.get(self.batch_size):
            obs = data.observations
            raw = obs if mean is None else obs * std + mean
            mirrored = raw[:, obs_i] * obs_s
            if mean is not None:
                mirrored = torch.clamp((mirrored - mean) / std, -clip, clip)
            mask = data.mask > 1e-8
            mu = self.policy.get_distribution(obs, data.lstm_states.pi, data.episode_starts)[0].distribution.mean
            mu_m = self.policy.get_distribution(mirrored, data.lstm_states.pi, data.episode_starts)[0].distribution.mean
            back = mu_m[:, act_i] * act_s
            loss = self.mirror_coef * ((mu - back) ** 2).sum(dim=1)[mask].mean()
            self.policy.optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
            losses.append(float(loss.detach()))
        if losses:
            self.logger.record("train/mirror_loss", float(np.mean(losses)))
