"""The environment's work for a batch of robots: one code path for ``SaWEnv`` and ``SaWVectorEnv``.

:class:`EnvBatch` holds ``n`` robots with one profile, recipe and RewardSpec. A step
maps the actions to PD setpoints for all of them at once, steps each robot's physics
(its own :class:`~sawbench.sim.robot.SimRobot`, drive law and delay line, as
``simulate`` runs it), reads each robot's state into arrays (:mod:`sawbench.envs.readings`),
then builds the reward states, evaluates the RewardSpec and assembles the observations
for the whole batch in one pass each. ``SaWEnv`` is a batch of one; the vector
environment a batch of ``num_envs``: both compute the same numbers for a robot.

Each robot draws its episodes and its per-step noise from its own generator, so a seed
replays an episode whatever else the batch holds.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any, Optional

import numpy as np
from gymnasium.error import ResetNeeded

from ..errors import SimulationError
from ..reward import (RECIPE_NAMES, Recipe, RewardSpec, compute_reward, load_recipe, resolve_reward_spec,
                      shipped_recipe)
from ..sim.adapters.policy_spec import PolicyController, PolicySpec
from ..sim.robot import SimRobot
from .drive import BatchPD, batchable
from .observe import ObservationBatch
from .randomization import DomainRandomizer, EpisodePlan, plan_episode
from .readings import foot_of_geom, read_robot, read_state_only, reads_of
from .state import Readings, StepStateBuilder
from .targets import robot_targets
from .training_spec import training_spec


def resolve_recipe(recipe: "Recipe | str | Path") -> tuple[Recipe, Optional[Path]]:
    """``(recipe, its file or None)`` from a Recipe, a shipped name (``sc``, ``sc_pp``, ``clock``) or a YAML path."""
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


class Robot:
    """One robot of the batch: its simulation, adapter, randomizer, generator and episode."""

    def __init__(self, profile: Any, spec: Optional[dict], recipe: Recipe):
        self.sim = SimRobot.from_profile(profile)
        self.spec = spec if spec is not None else training_spec(self.sim, recipe)
        # the generic adapter, without a network: its indices, action mapping and spec
        self.controller = PolicyController(PolicySpec.model_validate({**self.spec, "policy": "(trained)"}),
                                           None, self.sim)
        self.controller.reset(self.sim.model, 0)
        self.randomizer = DomainRandomizer(self.sim, int(self.spec["decimation"]))
        self.foot_of_geom = foot_of_geom(self.sim)
        self.rng: np.random.Generator = np.random.default_rng()
        self.plan: Optional[EpisodePlan] = None
        self.k = 0
        self.force_on = False
        self.ended = True


class EnvBatch:
    """``n`` robots of ``robot`` training under ``recipe`` and ``reward`` (module docstring)."""

    def __init__(self, n: int, robot: Any = "default-biped", recipe: Any = "sc", reward: Any = None):
        self.n = int(n)
        self.recipe, recipe_path = resolve_recipe(recipe)
        self.reward_spec = resolve_reward(reward, self.recipe, recipe_path)
        first = Robot(robot, None, self.recipe)
        self.recipe = self.recipe.for_robot(first.sim.profile.name)   # the robot's own ranges, if any
        self.robots = [first] + [Robot(robot, first.spec, self.recipe) for _ in range(self.n - 1)]
        self.spec = first.spec
        self.decimation = int(self.spec["decimation"])
        sim = first.sim
        self.physics_dt = sim.physics_dt_s
        self.dt = self.decimation * self.physics_dt
        self.max_steps = int(round(self.recipe.episode.duration_s / self.dt))
        self.robot_targets = robot_targets(sim)
        self.targets = self.robot_targets.targets
        c = first.controller
        self.n_action, self.order = c.n, c.order
        self.default, self.action_scale = c.default, c.action_scale
        self.action_clip = c.spec.action.clip
        self.gait = c.spec.gait
        self.obs = ObservationBatch(c, self.n)
        self.reads = reads_of(self.reward_spec)
        self.states = StepStateBuilder(self.n, self.n_action, self.dt)
        self.readings = Readings(self.n, len(self.robot_targets.arm_qpos_idx), sim.n_actuators)
        m = sim.model
        self.qpos, self.qvel = np.zeros((self.n, m.nq)), np.zeros((self.n, m.nv))
        self.sensordata = np.zeros((self.n, m.nsensordata))
        self.last_action = np.zeros((self.n, self.n_action))
        self.phase = np.zeros(self.n)
        self.encoder = np.zeros((self.n, self.n_action))     # policy order
        self.command = np.zeros((self.n, 3))
        sims = [r.sim for r in self.robots]
        #: The drive law of all robots at once (None: each robot steps its own drive).
        self.pd = BatchPD(sims) if batchable(sims) else None
        self.noise_std = self.recipe.observation_noise.model_dump()
        self.noisy = any(v > 0 for v in self.noise_std.values())
        #: Seconds spent per stage (``physics``, ``readings``, ``reward``, ``observation``) when a
        #: dict is set here (benchmarks/bench_train.py); None: not measured.
        self.timing: Optional[dict] = None

    # -- episodes ------------------------------------------------------------------------------

    def reset(self, i: int, rng: Optional[np.random.Generator] = None) -> tuple[np.ndarray, dict]:
        """Start an episode of robot ``i`` (with ``rng`` as its generator from now on, if given)."""
        r = self.robots[i]
        if rng is not None:
            r.rng = rng
        r.plan = plan = plan_episode(self.recipe, r.rng, r.sim)
        r.randomizer.apply(plan.domain)
        r.randomizer.start(plan)
        r.sim.set_external_force(None)
        if self.pd is not None:
            self.pd.sync(i)
        r.force_on, r.k, r.ended = False, 0, False
        self.last_action[i] = 0.0
        self.phase[i] = plan.clock_phase
        self.encoder[i] = plan.encoder_offset_rad[self.order]
        rows = np.array([i])
        read_robot(self, i)
        self.states.reset(rows, self.readings)
        self.command[i] = plan.command[0]
        obs = self._observe(rows)[0]
        return obs, {"command": plan.command[0].copy(), "domain": _plain(plan.domain)}

    def _observe(self, rows: np.ndarray) -> np.ndarray:
        noise = None
        if self.noisy:
            z = np.stack([self.robots[i].plan.noise[self.robots[i].k] for i in rows])
            noise = self.obs.noise(z, rows, self.noise_std)
        return self.obs.compute(self.qpos, self.qvel, self.sensordata, self.command, self.last_action, self.phase,
                                rows, noise, self.encoder)

    # -- a step --------------------------------------------------------------------------------

    def step(self, actions: np.ndarray, rows: np.ndarray) -> dict:
        """One control step of robots ``rows`` under ``actions`` ``(n, J)`` (rows of the batch).

        Returns arrays over ``rows``: ``obs``, ``reward``, ``terminated``, ``truncated``,
        ``weighted`` and ``raw`` (term → values), ``command`` (of the step), ``fall_reason``
        and ``failure`` (lists, None where there is none).
        """
        rows = np.asarray(rows, dtype=int)
        for i in rows:
            if self.robots[i].ended:
                raise ResetNeeded("sawbench/SaW-v0: the episode has ended (terminated or truncated) or was never "
                                  "started; call reset() before step()")
        a = np.asarray(actions, dtype=float)[rows]
        if self.action_clip is not None:
            a = np.clip(a, -self.action_clip, self.action_clip)
        self.last_action[rows] = a
        setpoints = self.default + self.action_scale * a           # policy order, as the adapter
        targets = np.empty_like(setpoints)
        targets[:, self.order] = setpoints - self.encoder[rows]     # the PD reads the same encoders
        step_phase = self.phase.copy()
        if self.gait is not None:
            self._advance_phase(rows)
        failure: list = [None] * len(rows)
        fall: list = [None] * len(rows)
        commands = np.zeros((len(rows), 3))
        timing = self.timing
        clock = time.perf_counter
        t0 = clock()
        forces: list = [None] * len(rows)
        substeps = np.zeros(len(rows), dtype=int)
        for j, i in enumerate(rows):
            r = self.robots[i]
            commands[j] = r.plan.command[r.k]
            self.command[i] = commands[j]
            force = r.plan.push_force[r.k]
            if force.any():
                r.sim.set_external_force(force)
                r.force_on, forces[j] = True, force
            elif r.force_on:
                r.sim.set_external_force(None)
                r.force_on = False
            r.k += 1
            substeps[j] = self._substeps(r)
        if self.pd is not None:
            failure = self.pd.step(rows, targets, substeps, forces)
        else:
            for j, i in enumerate(rows):
                try:
                    self.robots[i].sim.step(targets[j], int(substeps[j]))
                except SimulationError as exc:   # a blow-up (or a non-finite action) ends the episode, reward 0
                    failure[j] = str(exc)
        t1 = clock()
        for j, i in enumerate(rows):
            if failure[j] is not None:
                read_state_only(self, i)
                continue
            read_robot(self, i)
            fall[j] = self.robots[i].sim.fall_reason()
        if timing is not None:
            timing["physics"] = timing.get("physics", 0.0) + (t1 - t0)
            timing["readings"] = timing.get("readings", 0.0) + (clock() - t1)
        ok = np.array([f is None for f in failure])
        t3 = clock() if timing is not None else 0.0
        out = self._reward(rows, ok, step_phase)
        term = np.array([f is not None for f in fall]) & self.recipe.episode.end_on_fall
        if self.recipe.episode.min_reward is not None:
            term |= ok & (out["reward"] < self.recipe.episode.min_reward)
        term |= ~ok
        ks = np.array([self.robots[i].k for i in rows])
        trunc = (ks >= self.max_steps) & ~term
        for j, i in enumerate(rows):
            r = self.robots[i]
            self.command[i] = r.plan.command[min(r.k, self.max_steps - 1)]
            r.ended = bool(term[j] or trunc[j])
        t4 = clock() if timing is not None else 0.0
        obs = self._observe(rows)
        if timing is not None:
            for key, value in (("reward", t4 - t3), ("observation", clock() - t4)):
                timing[key] = timing.get(key, 0.0) + value
        if not ok.all():   # the state after a failure is not finite: the observation is cleaned
            bad = ~ok
            obs[bad] = np.clip(np.nan_to_num(obs[bad], nan=0.0, posinf=0.0, neginf=0.0), -self.obs_bound, self.obs_bound)
        out.update(obs=obs, terminated=term, truncated=trunc, command=commands, fall_reason=fall, failure=failure)
        return out

    @property
    def obs_bound(self) -> float:
        """The bound of every observation element (the spec's ``observation_clip``)."""
        return float(self.spec["observation_clip"])

    def _substeps(self, r: Robot) -> int:
        """Physics steps of robot ``r``'s step ``r.k - 1``: the control period, or with a rate jitter
        ``int(physics rate / (policy rate + jitter))``, as the authors' env computes it."""
        if r.plan.rate_jitter_hz is None:
            return self.decimation
        rate = 1.0 / self.recipe.control.dt_s + float(r.plan.rate_jitter_hz[r.k - 1])
        return max(1, int(1.0 / self.physics_dt / rate + 1e-9))

    def _advance_phase(self, rows: np.ndarray) -> None:
        g = self.gait
        step = g.frequency_hz / (1.0 / (self.decimation * self.physics_dt))   # the adapter's f / rate
        for i in rows:
            if not (g.stop_when_standing and not np.any(self.robots[i].plan.command[self.robots[i].k] != 0)):
                self.phase[i] = math.fmod(self.phase[i] + step, 1.0)

    def _reward(self, rows: np.ndarray, ok: np.ndarray, phase: np.ndarray) -> dict:
        names = list(self.reward_spec.used_terms())
        reward = np.zeros(len(rows))
        weighted = {name: np.zeros(len(rows)) for name in names}
        raw = {name: np.zeros(len(rows)) for name in names}
        good = rows[ok]
        if good.size:
            setpoints = self.default + self.action_scale * self.last_action
            state = self.states.build(good, self.command, setpoints, self.readings, phase)
            result = compute_reward(self.reward_spec, state, self.targets)
            reward[ok] = result.total
            for name in names:
                weighted[name][ok] = result.weighted[name]
                raw[name][ok] = result.terms[name]
        return {"reward": reward, "weighted": weighted, "raw": raw}


def _plain(domain: dict) -> dict:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in domain.items()}
