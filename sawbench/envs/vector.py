"""``SaWVectorEnv``: several SaW-v0 environments in one process, their reward evaluated at once.

The reward's terms are vectorized over robots (:mod:`sawbench.reward`), and for one robot
at a time their fixed cost per call dominates. This vector environment steps the physics
of each sub-environment (:meth:`SaWEnv.advance`), stacks their reward states into one of
leading shape ``(N,)``, evaluates the RewardSpec once, and finishes each step
(:meth:`SaWEnv.conclude`). Everything else is what Gymnasium's ``SyncVectorEnv`` does with
the same sub-environments: reset seeds ``seed + i``, the ``_key`` masks of the infos, and
the autoreset modes ``next_step`` (Gymnasium's default), ``same_step`` (the finished
episode's last observation and info in ``final_obs``/``final_info``) and ``disabled``.

It is the registered ``vector_entry_point`` of ``sawbench/SaW-v0``, so
``gymnasium.make_vec("sawbench/SaW-v0", num_envs=8, robot=...)`` (no ``vectorization_mode``,
or ``"vector_entry_point"``) builds it; options go as keywords (``autoreset_mode=``), not
through ``vector_kwargs``.
"""
from __future__ import annotations

from dataclasses import fields
from typing import Any, Optional

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..reward import RewardState, compute_reward
from .saw_env import SaWEnv


def stack_states(states: list[RewardState]) -> RewardState:
    """One reward state of leading shape ``(N,)`` from ``N`` single-robot states."""
    return RewardState(**{f.name: np.stack([getattr(s, f.name) for s in states]) for f in fields(RewardState)})


class SaWVectorEnv(VectorEnv):
    """``num_envs`` SaW-v0 environments with the same arguments, stepped in this process."""

    def __init__(self, num_envs: int, autoreset_mode: "AutoresetMode | str" = AutoresetMode.NEXT_STEP,
                 **env_kwargs: Any):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self.num_envs = int(num_envs)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.envs = [SaWEnv(**env_kwargs) for _ in range(self.num_envs)]
        first = self.envs[0]
        self.reward_spec, self._targets = first.reward_spec, first.reward_targets
        self.metadata = {**first.metadata, "autoreset_mode": self.autoreset_mode}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        self._done = np.zeros(self.num_envs, dtype=bool)   # episodes to reset at the next step

    def reset(self, *, seed: "int | list[Optional[int]] | None" = None, options: Optional[dict] = None):
        """Reset every sub-environment; ``seed`` ``s`` gives sub-environment ``i`` the seed ``s + i``."""
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"{len(seeds)} seeds for {self.num_envs} environments")
        infos: dict = {}
        for i, (env, s) in enumerate(zip(self.envs, seeds)):
            self._obs[i], info = env.reset(seed=s, options=options)
            infos = self._add_info(infos, info, i)
        self._done[:] = False
        return self._obs.copy(), infos

    def step(self, actions):
        """Step every sub-environment; the reward of all of them is evaluated in one call."""
        actions = np.asarray(actions)
        n = self.num_envs
        rewards, terminated, truncated = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        outcomes: list = [None] * n
        pending: list[tuple[int, RewardState]] = []
        for i, env in enumerate(self.envs):
            if self._done[i] and self.autoreset_mode == AutoresetMode.NEXT_STEP:
                obs, info = env.reset()
                outcomes[i] = (obs, 0.0, False, False, info)
                continue
            if self._done[i] and self.autoreset_mode == AutoresetMode.DISABLED:
                raise RuntimeError(f"environment {i} finished its episode; reset it first (autoreset disabled)")
            stepped = env.advance(actions[i])
            if isinstance(stepped, tuple):
                outcomes[i] = stepped
            else:
                pending.append((i, stepped))
        if pending:
            result = compute_reward(self.reward_spec, stack_states([s for _, s in pending]), self._targets)
            for j, (i, _) in enumerate(pending):
                weighted = {k: v[j] for k, v in result.weighted.items()}
                outcomes[i] = self.envs[i].conclude(float(result.total[j]), weighted,
                                                    {k: v[j] for k, v in result.terms.items()})
        infos: dict = {}
        for i, (obs, reward, term, trunc, info) in enumerate(outcomes):
            if (term or trunc) and self.autoreset_mode == AutoresetMode.SAME_STEP:
                infos = self._add_info(infos, {"final_obs": obs, "final_info": info}, i)
                obs, info = self.envs[i].reset()
            self._obs[i], rewards[i], terminated[i], truncated[i] = obs, reward, term, trunc
            infos = self._add_info(infos, info, i)
        self._done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            self._done[:] = False
        return self._obs.copy(), rewards, terminated, truncated, infos

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple:
        """``name`` of every sub-environment: called with the arguments if it is a method."""
        out = []
        for env in self.envs:
            attr = getattr(env, name)
            out.append(attr(*args, **kwargs) if callable(attr) else attr)
        return tuple(out)

    def get_attr(self, name: str) -> tuple:
        """Attribute ``name`` of every sub-environment."""
        return tuple(getattr(env, name) for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        """Close the sub-environments."""
        for env in self.envs:
            env.close()

