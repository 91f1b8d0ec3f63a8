"""``SaWVectorEnv``: ``num_envs`` SaW-v0 robots in one process, stepped as one batch.

The robots are an :class:`~sawbench.envs.batch.EnvBatch`: each has its own physics, but
the action mapping, the reward states, the RewardSpec and the observations are computed
for all of them in one pass each, and the infos are built as arrays directly. Everything
else is what Gymnasium's ``SyncVectorEnv`` does with the same sub-environments, and the
results are the same (tested): reset seeds ``seed + i``, the ``_key`` masks of the infos,
and the autoreset modes ``next_step`` (Gymnasium's default), ``same_step`` (the finished
episode's last observation and info in ``final_obs``/``final_info``) and ``disabled``.

It is the registered ``vector_entry_point`` of ``sawbench/SaW-v0``, so
``gymnasium.make_vec("sawbench/SaW-v0", num_envs=8, robot=...)`` (no ``vectorization_mode``,
or ``"vector_entry_point"``) builds it; options go as keywords (``autoreset_mode=``).
"""
from __future__ import annotations

from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .batch import EnvBatch
from .render import Camera


class SaWVectorEnv(VectorEnv):
    """``num_envs`` SaW-v0 robots with the same arguments, stepped in this process as one batch."""

    def __init__(self, num_envs: int, autoreset_mode: "AutoresetMode | str" = AutoresetMode.NEXT_STEP,
                 render_mode: Optional[str] = None, **env_kwargs: Any):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"SaW-v0 renders rgb_array frames only (render_mode {render_mode!r})")
        seed = env_kwargs.pop("seed", None)
        self.num_envs = int(num_envs)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.batch = b = EnvBatch(self.num_envs, **env_kwargs)
        self.reward_spec, self.recipe = b.reward_spec, b.recipe
        self.render_mode = render_mode
        self._cameras = [Camera(r.sim) for r in b.robots] if render_mode else None
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": round(1.0 / b.dt),
                         "autoreset_mode": self.autoreset_mode}
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (b.n_action,), dtype=np.float32)
        self.single_observation_space = gym.spaces.Box(-b.obs_bound, b.obs_bound, (b.obs.dim,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        self._done = np.zeros(self.num_envs, dtype=bool)   # episodes to reset at the next step
        self._first_seed = seed

    def reset(self, *, seed: "int | list[Optional[int]] | None" = None, options: Optional[dict] = None):
        """Reset every robot; ``seed`` ``s`` gives robot ``i`` the seed ``s + i``."""
        if seed is None and self._first_seed is not None:
            seed = self._first_seed
        self._first_seed = None
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"{len(seeds)} seeds for {self.num_envs} environments")
        infos: dict = {}
        for i, s in enumerate(seeds):
            self._obs[i], info = self._reset_one(i, s)
            infos = self._add_info(infos, info, i)
        self._done[:] = False
        return self._obs.copy(), infos

    def _reset_one(self, i: int, seed: Optional[int] = None):
        robot = self.batch.robots[i]
        fresh = seed is not None or not getattr(robot, "seeded", False)
        if fresh:
            robot.seeded = True
        return self.batch.reset(i, seeding.np_random(seed)[0] if fresh else None)

    def step(self, actions):
        """Step every robot; the batch does the reward and the observations of all of them at once."""
        actions = np.asarray(actions, dtype=float)
        n = self.num_envs
        if self.autoreset_mode == AutoresetMode.DISABLED and self._done.any():
            raise ResetNeeded(f"environment {int(np.flatnonzero(self._done)[0])} finished its episode; reset it "
                              "first (autoreset disabled)")
        restart = np.flatnonzero(self._done) if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.zeros(0, int)
        rows = np.flatnonzero(~self._done) if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.arange(n)
        rewards, terminated, truncated = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        infos: dict = {}
        if rows.size:
            out = self.batch.step(actions, rows)
            self._obs[rows] = out["obs"]
            rewards[rows], terminated[rows], truncated[rows] = out["reward"], out["terminated"], out["truncated"]
            ended = (out["terminated"] | out["truncated"]) if self.autoreset_mode == AutoresetMode.SAME_STEP \
                else np.zeros(rows.size, dtype=bool)
            # a robot reset in this step reports its reset's info (its step's is in final_info)
            infos = step_infos(n, rows[~ended], _subset(out, ~ended)) if (~ended).any() else {}
            if self.autoreset_mode == AutoresetMode.SAME_STEP:
                for j in np.flatnonzero(ended):
                    i = int(rows[j])
                    infos = self._add_info(infos, {"final_obs": out["obs"][j], "final_info": one_info(out, j)}, i)
                    self._obs[i], info = self._reset_one(i)
                    infos = self._add_info(infos, info, i)
        for i in restart:
            self._obs[i], info = self._reset_one(int(i))
            infos = self._add_info(infos, info, int(i))
        self._done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            self._done[:] = False
        return self._obs.copy(), rewards, terminated, truncated, infos

    def render(self):
        """A tuple of RGB frames, one per robot (``render_mode="rgb_array"``), else None."""
        if self._cameras is None:
            return None
        return tuple(cam.frame(r.sim) for cam, r in zip(self._cameras, self.batch.robots))

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple:
        """``name`` of the vector environment for every robot (a method is called)."""
        attr = getattr(self, name)
        return tuple(attr(*args, **kwargs) if callable(attr) else attr for _ in range(self.num_envs))

    def get_attr(self, name: str) -> tuple:
        """Attribute ``name`` of the batch (or this environment), once per robot."""
        value = getattr(self.batch, name) if hasattr(self.batch, name) else getattr(self, name)
        return tuple(value for _ in range(self.num_envs))

    def controller_spec_template(self) -> dict:
        """The robots' policy spec without its ``policy`` file (:meth:`SaWEnv.controller_spec_template`)."""
        import copy
        return copy.deepcopy(self.batch.spec)

    def close_extras(self, **kwargs: Any) -> None:
        """Close the renderers."""
        for cam in self._cameras or []:
            cam.close()


def _subset(out: dict, keep: np.ndarray) -> dict:
    """The rows ``keep`` (a mask) of a batch step's result."""
    idx = np.flatnonzero(keep)
    return {"weighted": {k: v[idx] for k, v in out["weighted"].items()},
            "raw": {k: v[idx] for k, v in out["raw"].items()}, "command": out["command"][idx],
            "fall_reason": [out["fall_reason"][j] for j in idx], "failure": [out["failure"][j] for j in idx]}


def one_info(out: dict, j: int) -> dict:
    """The info a single environment returns for row ``j`` of a batch step."""
    info: dict[str, Any] = {"reward_terms": {k: float(v[j]) for k, v in out["weighted"].items()},
                            "reward_terms_raw": {k: float(v[j]) for k, v in out["raw"].items()},
                            "command": out["command"][j]}
    if out["fall_reason"][j] is not None:
        info["fall_reason"] = out["fall_reason"][j]
    if out["failure"][j] is not None:
        info["numerical_failure"] = out["failure"][j]
    return info


def step_infos(n: int, rows: np.ndarray, out: dict) -> dict:
    """The vector info of a batch step of ``rows``, as Gymnasium's ``_add_info`` would build it
    from :func:`one_info` of each row (arrays of ``n`` with ``_key`` masks)."""
    mask = np.zeros(n, dtype=bool)
    mask[rows] = True

    def terms(values: dict) -> dict:
        out_terms = {}
        for name, v in values.items():
            a = np.zeros(n)
            a[rows] = v
            out_terms[name], out_terms[f"_{name}"] = a, mask.copy()
        return out_terms

    command = np.zeros((n, 3))
    command[rows] = out["command"]
    infos = {"reward_terms": terms(out["weighted"]), "_reward_terms": mask.copy(),
             "reward_terms_raw": terms(out["raw"]), "_reward_terms_raw": mask.copy(),
             "command": command, "_command": mask.copy()}
    for key, values in (("fall_reason", out["fall_reason"]), ("numerical_failure", out["failure"])):
        hit = [j for j, v in enumerate(values) if v is not None]
        if hit:
            a, m = np.full(n, None, dtype=object), np.zeros(n, dtype=bool)
            for j in hit:
                a[rows[j]], m[rows[j]] = values[j], True
            infos[key], infos[f"_{key}"] = a, m
    return infos
