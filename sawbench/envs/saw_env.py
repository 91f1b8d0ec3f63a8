"""``sawbench/SaW-v0``: a Gymnasium environment of standing and walking on a sawbench robot.

One robot profile (the same :class:`~sawbench.sim.robot.SimRobot`, drives and fall
criteria as ``sawbench simulate``), one training recipe (episodes, commands, pushes,
randomization, noise) and one RewardSpec (default: the recipe's). The observation and the
action are those of the robot's training spec (:mod:`sawbench.envs.training_spec`), the
generic policy adapter's, so a policy trained here runs unchanged in ``simulate``
(:meth:`SaWEnv.controller_spec_template`). The work is :class:`~sawbench.envs.batch.EnvBatch`'s,
with a batch of one; docs/gym.md has the details.
"""
from __future__ import annotations

import copy
from typing import Any, Optional

import gymnasium as gym
import numpy as np

from .batch import EnvBatch, resolve_recipe, resolve_reward  # noqa: F401 (part of this module's API)
from .render import Camera


class SaWEnv(gym.Env):
    """Standing and walking on ``robot`` under ``recipe``, rewarded by ``reward`` (module docstring).

    ``robot``: a shipped profile name (``default-biped``, ``digit``, ``booster-t1``), a profile
    YAML or a :class:`~sawbench.sim.profile.RobotProfile`; ``recipe``: ``sc``, ``sc_pp``,
    ``clock``, a recipe YAML or a :class:`~sawbench.reward.Recipe`; ``reward``: None (the
    recipe's), a RewardSpec, a shipped name or a YAML path; ``seed``: the seed of the first
    :meth:`reset` when it is given none; ``render_mode``: None or ``"rgb_array"``
    (``width`` × ``height`` frames from a camera following the base).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, robot: Any = "default-biped", recipe: Any = "sc", reward: Any = None,
                 seed: Optional[int] = None, render_mode: Optional[str] = None, width: int = 640, height: int = 480):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"SaW-v0 renders rgb_array frames only (render_mode {render_mode!r}); "
                             "for a video of a benchmark trial use sawbench simulate --video")
        self.batch = EnvBatch(1, robot, recipe, reward)
        b = self.batch
        self.recipe, self.reward_spec = b.recipe, b.reward_spec
        self.decimation, self.dt, self.max_steps = b.decimation, b.dt, b.max_steps
        self.render_mode = render_mode
        self._camera = Camera(self.robot, width, height) if render_mode == "rgb_array" else None
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dt)}
        self.action_space = gym.spaces.Box(-1.0, 1.0, (b.n_action,), dtype=np.float32)
        clip = b.obs_bound
        self.observation_space = gym.spaces.Box(-clip, clip, (b.obs.dim,), dtype=np.float32)
        self._first_seed = seed

    @property
    def robot(self):
        """The simulated robot (:class:`~sawbench.sim.robot.SimRobot`)."""
        return self.batch.robots[0].sim

    @property
    def controller(self):
        """The generic adapter of the training spec (its observation and action mapping)."""
        return self.batch.robots[0].controller

    @property
    def _plan(self):
        return self.batch.robots[0].plan

    def controller_spec_template(self) -> dict:
        """The generic policy spec (``kind: policy``) of this env without its ``policy`` file:
        add ``policy: <network file>`` and ``sawbench simulate`` runs the trained network."""
        return copy.deepcopy(self.batch.spec)

    @property
    def reward_targets(self):
        """The robot's reward targets (:class:`~sawbench.reward.RewardTargets`)."""
        return self.batch.targets

    # -- the episode -------------------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Start an episode: draw domain, commands, pushes and first state, stand the robot up."""
        if seed is None and self._first_seed is not None:
            seed = self._first_seed
        self._first_seed = None
        super().reset(seed=seed)
        return self.batch.reset(0, self.np_random)

    def step(self, action):
        """One control step: setpoints from ``action``, the physics, the reward, the observation.

        After the episode has ended (terminated or truncated), and before the first
        :meth:`reset`, it raises Gymnasium's :class:`~gymnasium.error.ResetNeeded`.
        """
        out = self.batch.step(np.asarray(action, dtype=float)[None, :], np.array([0]))
        info: dict[str, Any] = {"reward_terms": {k: float(v[0]) for k, v in out["weighted"].items()},
                                "reward_terms_raw": {k: float(v[0]) for k, v in out["raw"].items()},
                                "command": out["command"][0]}
        if out["fall_reason"][0] is not None:
            info["fall_reason"] = out["fall_reason"][0]
        if out["failure"][0] is not None:
            info["numerical_failure"] = out["failure"][0]
        return (out["obs"][0], float(out["reward"][0]), bool(out["terminated"][0]), bool(out["truncated"][0]), info)

    def render(self):
        """An RGB frame ``(height, width, 3)`` of the robot (``render_mode="rgb_array"``), else None."""
        if self._camera is None:
            return None
        return self._camera.frame(self.robot)

    def close(self):
        if self._camera is not None:
            self._camera.close()
            self._camera = None


def make_env(**kwargs) -> gym.Env:
    """The registered entry point: a :class:`SaWEnv` in a ``TimeLimit`` of its recipe's episode,
    so ``env.spec.max_episode_steps`` is the episode's length in control steps."""
    env = SaWEnv(**kwargs)
    return gym.wrappers.TimeLimit(env, env.max_steps)
