"""The RecurrentPPO model for a config, and the callbacks of a run: reward log, checkpoints, progress.

sb3-contrib's ``RecurrentPPO`` with ``MlpLstmPolicy`` (docs/train.md says why). The reward
log (``reward_log.csv``) gets one row per rollout:

- ``step``: environment steps so far (summed over the environments);
- ``episodes``: episodes finished so far;
- ``episode_reward_mean``, ``episode_length_mean``: over the episodes finished during the
  rollout (empty when none finished); the reward is the environment's, before any scaling;
- ``reward_mean``: the environment's reward per control step, averaged over the rollout;
- ``term_<name>``: per reward term of ``info["reward_terms"]``, its mean per control step
  over the rollout's steps (when the environment reports terms);
- ``share_<phase>`` and ``<phase>_term_<name>`` for each command phase of
  :data:`~sawbench.train.vecenv.PHASES` (when the environment reports ``info["command"]``):
  the share of the rollout's steps under a command of that phase, and each term's mean per
  control step over those steps (empty when there were none).

Checkpoints are ``checkpoints/step_XXXXXX.zip`` (the model after the update that learnt
from the rollout ending at step XXXXXX, loadable with ``RecurrentPPO.load``; the last one is
the exported policy) with, when observations are normalised, the normaliser's statistics
beside it (``step_XXXXXX.vecnormalize.pkl``, ``VecNormalize.load``).
"""
from __future__ import annotations

import csv
import math
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from .config import TrainConfig
from .vecenv import PHASES, command_phase, flat_terms

#: ``progress(step, total, stats)``: called after every vector step with ``stats`` empty, and at
#: the end of every rollout with that rollout's row of the reward log (``rollout_end`` true).
ProgressCallback = Callable[[int, int, dict], None]
#: The fixed columns of ``reward_log.csv`` (the ``term_<name>`` columns follow).
LOG_COLUMNS = ("step", "episodes", "episode_reward_mean", "episode_length_mean", "reward_mean", "elapsed_s",
               "env_s", "policy_s", "update_s")


def build_model(venv, config: TrainConfig, resume: Optional[Path] = None):
    """A ``RecurrentPPO`` (``MlpLstmPolicy``, CPU) on ``venv`` (wrapped in ``VecNormalize`` when asked),
    or, with ``resume``, the checkpoint ``resume`` (a ``step_XXXXXX.zip``) and its normaliser.

    Returns ``(model, venv)``, the environment the model steps (the normaliser, if any).
    """
    from .mirror import MirrorRecurrentPPO

    if resume is not None:
        stats = Path(str(resume)[:-4] + ".vecnormalize.pkl")
        if stats.is_file():
            venv = VecNormalize.load(str(stats), venv)
        model = MirrorRecurrentPPO.load(str(resume), env=venv, device="cpu")
        model.mirror_coef = config.mirror_coef
        return model, venv
    if config.normalize_observations or config.normalize_rewards:
        venv = VecNormalize(venv, norm_obs=config.normalize_observations, norm_reward=config.normalize_rewards,
                            gamma=config.gamma)
    model = MirrorRecurrentPPO(
        "MlpLstmPolicy", venv, n_steps=config.n_steps, batch_size=config.batch_size, n_epochs=config.n_epochs,
        learning_rate=config.learning_rate, gamma=config.gamma, gae_lambda=config.gae_lambda,
        clip_range=config.clip_range, ent_coef=config.ent_coef, vf_coef=config.vf_coef,
        max_grad_norm=config.max_grad_norm, policy_kwargs=config.policy_kwargs(), seed=config.seed,
        device="cpu", verbose=0)
    if not config.learn_std:   # a fixed exploration noise, as the authors train
        model.policy.log_std.requires_grad_(False)
    model.mirror_coef = config.mirror_coef
    return model, venv


def checkpoint_name(step: int) -> str:
    """``step_XXXXXX`` (at least six digits)."""
    return f"step_{step:06d}"


def save_checkpoint(model, folder: Path, step: int) -> Path:
    """Save ``model`` (and its observation normaliser) as ``folder/step_XXXXXX.zip``; return the zip."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{checkpoint_name(step)}.zip"
    model.save(path)
    env = model.get_env()
    if isinstance(env, VecNormalize):
        env.save(str(folder / f"{checkpoint_name(step)}.vecnormalize.pkl"))
    return path


class TrainingCallback(BaseCallback):
    """Writes the reward log, saves checkpoints and reports progress (see the module docstring)."""

    def __init__(self, out: Path, config: TrainConfig, progress: Optional[ProgressCallback] = None,
                 adapter=None, time_limit_s: Optional[float] = None, start_step: int = 0):
        super().__init__(verbose=0)
        self.out = out
        self.config = config
        self.progress = progress
        self.adapter = adapter
        self.time_limit_s = time_limit_s
        self.stopped_by_time = False
        self._t0 = time.perf_counter()
        self._rollout_t0 = self._update_t0 = None
        self._times = {"env_s": 0.0, "policy_s": 0.0, "update_s": 0.0}
        self._env0 = 0.0
        self._first_of_rollout = False
        self._rollouts = 0
        self.log_path = out / "reward_log.csv"
        self.checkpoints: list[Path] = []
        self.rows: list[dict] = []
        self.term_names: Optional[list[str]] = None
        self.episodes = 0
        interval = config.checkpoint_interval
        self._next_checkpoint = (start_step // interval + 1) * interval
        self._pending: Optional[int] = None
        self._last = {"episode_reward_mean": None, "episode_length_mean": None}
        self._clear_rollout()

    def _clear_rollout(self) -> None:
        self._ep_rewards: list[float] = []
        self._ep_lengths: list[int] = []
        self._term_sums: dict[str, float] = {}
        self._term_steps = 0
        self._phase_sums: dict[str, dict[str, float]] = {p: {} for p in PHASES}
        self._phase_steps: dict[str, int] = {p: 0 for p in PHASES}
        self._reward_sum = 0.0
        self._reward_steps = 0

    def _rewards(self) -> np.ndarray:
        env = self.training_env
        if isinstance(env, VecNormalize):
            return np.asarray(env.get_original_reward(), float)
        return np.asarray(self.locals.get("rewards", []), float)

    def _on_step(self) -> bool:
        if self._first_of_rollout:
            self._first_of_rollout = False
            if (self.time_limit_s is not None and self._rollouts > 1
                    and time.perf_counter() - self._t0 >= self.time_limit_s):
                self.stopped_by_time = True
                return False     # stops before this rollout: the last full rollout was the last update
        infos = self.locals.get("infos", [])
        rewards = self._rewards()
        self._reward_sum += float(rewards.sum())
        self._reward_steps += int(rewards.size)
        for info in infos:
            terms = flat_terms(info.get("reward_terms")) if self.adapter is None else None   # the adapter sums them
            if terms:
                self._term_steps += 1
                for name, value in terms.items():
                    self._term_sums[name] = self._term_sums.get(name, 0.0) + value
                if info.get("command") is not None:
                    self._add_phase(PHASES[int(command_phase(info["command"]))], terms, 1)
            episode = info.get("episode")
            if episode is not None:
                self.episodes += 1
                self._ep_rewards.append(float(episode["r"]))
                self._ep_lengths.append(int(episode["l"]))
        if self.num_timesteps >= self._next_checkpoint:
            # saved once the update that learns from this rollout is done (next rollout start, or the end)
            self._pending = self.num_timesteps
            interval = self.config.checkpoint_interval
            self._next_checkpoint = (self.num_timesteps // interval + 1) * interval
        if self.progress is not None:
            self.progress(min(self.num_timesteps, self.config.steps), self.config.steps, {})
        return True

    def _on_rollout_end(self) -> None:
        now = time.perf_counter()
        if self.adapter is not None:
            sums, steps = self.adapter.take_terms()
            for name, value in sums.items():
                self._term_sums[name] = self._term_sums.get(name, 0.0) + value
            self._term_steps += steps
            for phase, (phase_sums, phase_steps) in self.adapter.take_phases().items():
                self._add_phase(phase, phase_sums, phase_steps)
            env = self.adapter.env_seconds - self._env0
            self._times["env_s"] += env
            self._times["policy_s"] += (now - self._rollout_t0) - env
        self._update_t0 = now
        row: dict = {"step": self.num_timesteps, "episodes": self.episodes,
                     "episode_reward_mean": float(np.mean(self._ep_rewards)) if self._ep_rewards else None,
                     "episode_length_mean": float(np.mean(self._ep_lengths)) if self._ep_lengths else None,
                     "reward_mean": self._reward_sum / self._reward_steps if self._reward_steps else None}
        row.update(elapsed_s=now - self._t0, **self._times)
        if self.term_names is None and self._term_sums:
            self.term_names = sorted(self._term_sums)
        for name in self.term_names or []:
            row[f"term_{name}"] = (self._term_sums.get(name, 0.0) / self._term_steps) if self._term_steps else None
        if self.term_names and sum(self._phase_steps.values()):
            total = sum(self._phase_steps.values())
            for phase in PHASES:
                n = self._phase_steps[phase]
                row[f"share_{phase}"] = n / total
                for name in self.term_names:
                    row[f"{phase}_term_{name}"] = self._phase_sums[phase].get(name, 0.0) / n if n else None
        if row["episode_reward_mean"] is not None:
            self._last = {k: row[k] for k in ("episode_reward_mean", "episode_length_mean")}
        self.rows.append(row)
        self._write_row(row)
        self._clear_rollout()
        if self.progress is not None:
            self.progress(min(self.num_timesteps, self.config.steps), self.config.steps, {**row, "rollout_end": True})

    def _add_phase(self, phase: str, sums: dict[str, float], steps: int) -> None:
        self._phase_steps[phase] += steps
        for name, value in sums.items():
            self._phase_sums[phase][name] = self._phase_sums[phase].get(name, 0.0) + value

    def _write_row(self, row: dict) -> None:
        columns = list(LOG_COLUMNS) + [f"term_{n}" for n in self.term_names or []]
        if any(f"share_{p}" in row for p in PHASES):
            columns += [f"share_{p}" for p in PHASES]
            columns += [f"{p}_term_{n}" for p in PHASES for n in self.term_names or []]
        new = not self.log_path.exists()
        if not new:   # a resumed run appends to the rows it was given, under their header
            with self.log_path.open(newline="", encoding="utf-8") as f:
                columns = next(csv.reader(f), columns)
        with self.log_path.open("a", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
            if new:
                writer.writeheader()
            writer.writerow({k: _cell(row.get(k)) for k in columns})

    def _save_pending(self) -> None:
        if self._pending is not None:
            self.checkpoints.append(save_checkpoint(self.model, self.out / "checkpoints", self._pending))
            self._pending = None

    def _on_rollout_start(self) -> None:
        now = time.perf_counter()
        if self._rollout_t0 is None:    # the clock of the time limit starts with the first rollout
            self._t0 = now
        if self._update_t0 is not None:
            self._times["update_s"] += now - self._update_t0
            self._update_t0 = None
        self._save_pending()   # the previous rollout's update is done
        self._rollout_t0 = time.perf_counter()
        self._env0 = self.adapter.env_seconds if self.adapter is not None else 0.0
        self._first_of_rollout = True
        self._rollouts += 1

    @property
    def trained_steps(self) -> int:
        """Steps of the rollouts the model learnt from (a run stopped by its time limit may have
        begun one more rollout)."""
        return int(self.rows[-1]["step"]) if self.rows else int(self.num_timesteps)

    def _on_training_end(self) -> None:
        if self._update_t0 is not None:
            self._times["update_s"] += time.perf_counter() - self._update_t0
            self._update_t0 = None
        if self._pending is None:   # the last step was no checkpoint step: the final model is one
            self._pending = self.trained_steps
        self._save_pending()


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
