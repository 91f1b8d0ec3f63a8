"""``sawbench/SaW-v0``: a Gymnasium environment of standing and walking on a sawbench robot.

One robot profile (the same :class:`~sawbench.sim.robot.SimRobot`, drives and fall
criteria as ``sawbench simulate``), one training recipe (episodes, commands, pushes,
domain randomization) and one RewardSpec (default: the paper's Table I). The observation
and the action are those of the robot's training spec (:mod:`sawbench.envs.training_spec`),
computed by the generic policy adapter's own code
(:class:`~sawbench.sim.adapters.policy_spec.PolicyController`), so a policy trained here runs
unchanged in ``simulate`` (:meth:`SaWEnv.controller_spec_template`). docs/gym.md has the
details.
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Optional

import gymnasium as gym
import numpy as np

from ..errors import SimulationError
from ..reward import (RECIPE_NAMES, Recipe, RewardSpec, RewardState, compute_reward, load_recipe, resolve_reward_spec,
                      shipped_recipe)
from ..sim.adapters.policy_spec import PolicyController, PolicySpec
from ..sim.controller import Command, Observation
from ..sim.robot import SimRobot
from .randomization import DomainRandomizer, EpisodePlan, plan_episode
from .state import StepStateBuilder
from .targets import robot_targets
from .training_spec import training_spec


def resolve_recipe(recipe: "Recipe | str | Path") -> tuple[Recipe, Optional[Path]]:
    """``(recipe, its file or None)`` from a Recipe, a shipped name (``sc``, ``sc_pp``) or a YAML path."""
    if isinstance(recipe, Recipe):
        return recipe, None
    text = str(recipe)
    if text in RECIPE_NAMES:
        return shipped_recipe(text), None
    path = Path(text)
    if path.suffix in (".yaml", ".yml") or path.is_file():
        return load_recipe(path), path
    return shipped_recipe(text), None   # raises LookupFailed listing the shipped recipes


def resolve_reward(reward: "RewardSpec | str | Path | None", recipe: Recipe, recipe_path: Optional[Path]) -> RewardSpec:
    """The RewardSpec: ``reward`` (a spec, a shipped name or a YAML path), else the recipe's."""
    if isinstance(reward, RewardSpec):
        return reward
    if reward is None:
        return resolve_reward_spec(recipe.reward, recipe_path)
    return resolve_reward_spec(str(reward))


class SaWEnv(gym.Env):
    """Standing and walking on ``robot`` under ``recipe``, rewarded by ``reward`` (module docstring).

    ``robot``: a shipped profile name (``default-biped``, ``digit``, ``booster-t1``), a profile
    YAML or a :class:`~sawbench.sim.profile.RobotProfile`; ``recipe``: ``sc``, ``sc_pp``, a
    recipe YAML or a :class:`~sawbench.reward.Recipe`; ``reward``: None (the recipe's), a
    RewardSpec, a shipped name or a YAML path; ``seed``: the seed of the first
    :meth:`reset` when it is given none.
    """

    metadata = {"render_modes": [], "render_fps": 50}

    def __init__(self, robot: Any = "default-biped", recipe: Any = "sc", reward: Any = None,
                 seed: Optional[int] = None, render_mode: Optional[str] = None):
        if render_mode is not None:
            raise ValueError(f"SaW-v0 renders nothing (render_mode {render_mode!r}); use sawbench simulate --video")
        self.recipe, recipe_path = resolve_recipe(recipe)
        self.reward_spec = resolve_reward(reward, self.recipe, recipe_path)
        self.robot = SimRobot.from_profile(robot)
        self._spec = training_spec(self.robot, self.recipe)
        self.decimation = int(self._spec["decimation"])
        # the generic adapter, without a network: its observation and action mapping
        self.controller = PolicyController(PolicySpec.model_validate({**self._spec, "policy": "(trained)"}),
                                           None, self.robot)
        self.controller.reset(self.robot.model, 0)
        self._targets = robot_targets(self.robot)
        self.dt = self.decimation * self.robot.physics_dt_s
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dt)}
        self.max_steps = int(round(self.recipe.episode.duration_s / self.dt))
        self._states = StepStateBuilder(self.robot, self._targets, self.dt)
        self._randomizer = DomainRandomizer(self.robot, self.decimation)
        n = self.controller.n
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)
        clip = float(self._spec["observation_clip"])
        self.observation_space = gym.spaces.Box(-clip, clip, (self.controller.obs_dim,), dtype=np.float32)
        self._first_seed = seed
        self._plan: Optional[EpisodePlan] = None
        self._k = 0
        self._force_on = False

    # -- the spec a trained policy runs with -------------------------------------------------

    def controller_spec_template(self) -> dict:
        """The generic policy spec (``kind: policy``) of this env without its ``policy`` file:
        add ``policy: <network file>`` and ``sawbench simulate`` runs the trained network."""
        return copy.deepcopy(self._spec)

    @property
    def reward_targets(self):
        """The robot's reward targets (:class:`~sawbench.reward.RewardTargets`)."""
        return self._targets.targets

    # -- the episode -------------------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Start an episode: draw domain, commands and pushes from the recipe, stand the robot up."""
        if seed is None and self._first_seed is not None:
            seed = self._first_seed
        self._first_seed = None
        super().reset(seed=seed)
        self._plan = plan_episode(self.recipe, self.np_random)
        self._randomizer.apply(self._plan.domain)
        robot = self.robot
        robot.set_external_force(None)
        self._force_on = False
        self.controller.reset(robot.model, 0)
        self._states.reset()
        self._k = 0
        return self._observe(self._plan.command[0]), {"command": self._plan.command[0].tolist(),
                                                      "domain": _plain(self._plan.domain)}

    def _observe(self, command: np.ndarray) -> np.ndarray:
        d = self.robot.data
        obs = Observation(time_s=float(d.time), qpos=d.qpos, qvel=d.qvel, sensordata=d.sensordata)
        x = self.controller.observation_vector(obs, Command(*(float(c) for c in command)))
        return x.astype(np.float32)

    def step(self, action):
        """One control step: setpoints from ``action``, ``decimation`` physics steps, the reward."""
        state = self.advance(action)
        if isinstance(state, tuple):
            return state
        result = compute_reward(self.reward_spec, state, self._targets.targets)
        return self.conclude(float(result.total), result.weighted, result.terms)

    def advance(self, action) -> "RewardState | tuple":
        """The first half of :meth:`step`: the physics of one control step. Returns the reward
        state to evaluate, or, when the simulation failed, the whole step's outcome."""
        if self._plan is None:
            raise RuntimeError("call reset() before step()")
        plan, k, robot = self._plan, self._k, self.robot
        command = plan.command[k]
        setpoints = self.controller.apply_action(np.asarray(action, dtype=float), Command(*(float(c) for c in command)))
        force = plan.push_force[k]
        if force.any():
            robot.set_external_force(force)
            self._force_on = True
        elif self._force_on:
            robot.set_external_force(None)
            self._force_on = False
        self._k = k + 1
        try:
            robot.step(setpoints, self.decimation)
        except SimulationError as exc:   # a blow-up (or a non-finite action) ends the episode, reward 0
            return self._failed(str(exc), command)
        return self._states.build(command, setpoints[self.controller.order])

    def conclude(self, reward: float, weighted: dict, raw: dict):
        """The second half of :meth:`step`, given the reward of the state :meth:`advance` returned
        (``weighted`` and ``raw``: each term's value, weighted and as Table I defines it)."""
        info: dict[str, Any] = {
            "reward_terms": {name: float(v) for name, v in weighted.items()},
            "reward_terms_raw": {name: float(v) for name, v in raw.items()},
            "command": self._plan.command[self._k - 1].tolist(),
        }
        fall = self.robot.fall_reason()
        if fall is not None:
            info["fall_reason"] = fall
        terminated = fall is not None and self.recipe.episode.end_on_fall
        truncated = self._k >= self.max_steps and not terminated
        obs = self._observe(self._plan.command[min(self._k, self.max_steps - 1)])
        return obs, float(reward), terminated, truncated, info

    def _failed(self, message: str, command: np.ndarray):
        """The step that ended in a simulation failure: terminated, reward and terms 0."""
        zeros = {name: 0.0 for name in self.reward_spec.used_terms()}
        info = {"reward_terms": zeros, "reward_terms_raw": dict(zeros), "command": command.tolist(),
                "numerical_failure": message}
        obs = np.nan_to_num(self._observe(command), nan=0.0, posinf=0.0, neginf=0.0)
        return np.clip(obs, self.observation_space.low, self.observation_space.high), 0.0, True, False, info


def _plain(domain: dict) -> dict:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in domain.items()}
