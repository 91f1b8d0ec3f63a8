"""``train_policy``: one training run from the robot and recipe to a controller spec ``simulate`` loads.

The output folder (docs/train.md lists every file) is built in a staging folder beside it
and moved into place whole when the run has finished, so ``DIR`` is either absent, the
previous complete run, or this complete run; never half-written.
"""
from __future__ import annotations

import platform
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import yaml

from .. import __version__
from ..errors import ValidationError
from ..outputs import files_not_in, listing, read_manifest, staging_folder, swap_into_place, write_manifest
from .config import TrainConfig
from .extras import require_training_extras

#: Gymnasium id of the sawbench environment.
ENV_ID = "sawbench/SaW-v0"
#: The list of the files a run wrote, kept in its folder (marks the folder as a training output).
MANIFEST = ".sawbench-train"
#: The run's own description (robot, recipe, config, compute) inside the output folder.
RUN_FILE = "training.yaml"


@dataclass
class TrainResult:
    """What a run wrote and measured."""

    out: Path
    spec: Path
    policy: Path
    reward_log: Path
    curve: Path
    checkpoints: list[Path] = field(default_factory=list)
    steps: int = 0
    episodes: int = 0
    wall_time_s: float = 0.0
    cpu_time_s: float = 0.0
    last: dict = field(default_factory=dict)

    @property
    def steps_per_s(self) -> float:
        """Environment steps per second of wall time, training updates included."""
        return self.steps / self.wall_time_s if self.wall_time_s > 0 else 0.0


def check_output_folder(out: Path, force: bool) -> None:
    """Refuse ``out`` when it exists, unless ``force`` and it is a previous training output."""
    if not out.exists():
        if not out.parent.is_dir():
            raise ValidationError(f"{out}: its parent folder {out.parent} does not exist")
        return
    if not out.is_dir():
        raise ValidationError(f"{out}: exists and is not a folder; give a new folder for the training run")
    if not (out / MANIFEST).is_file():
        if any(out.iterdir()):
            raise ValidationError(f"{out}: exists and is not the output of `sawbench train`; choose a new folder")
        return
    if not force:
        raise ValidationError(f"{out}: holds a previous training run; pass --force to replace it")
    foreign = files_not_in(out, (read_manifest(out, MANIFEST) or set()) | {MANIFEST})
    if foreign:  # --force replaces the folder whole: never with a file of the user's in it
        raise ValidationError(f"{out}: holds files that `sawbench train` did not write ({listing(foreign)}); "
                              "--force only replaces a training run's own files. Move them out, or train into "
                              "another folder")


def _resumed_rows(checkpoint: Path, step: int, stage: Path) -> None:
    """Copy the reward log of the run ``checkpoint`` belongs to, up to ``step``, into ``stage``."""
    import csv

    log = checkpoint.parent.parent / "reward_log.csv"
    if not log.is_file():
        return
    with log.open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    keep = [rows[0]] + [r for r in rows[1:] if r and int(float(r[0])) <= step]
    with (stage / "reward_log.csv").open("w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows(keep)


def train_policy(robot: str, recipe: str = "sc", steps: int = 100_000, out: str | Path = "train", seed: int = 0,
                 n_envs: int = 16, progress=None, reward: Optional[str] = None, force: bool = False,
                 resume: Optional[str | Path] = None, time_limit_s: Optional[float] = None,
                 hyperparameters: str = "default", tensorboard: bool = False, **options) -> TrainResult:
    """Train a recurrent PPO policy on ``sawbench/SaW-v0`` for ``robot`` and ``recipe``; write ``out``.

    ``options`` are further :class:`TrainConfig` fields (``n_steps``, ``batch_size``, ...);
    ``hyperparameters`` ``authors`` starts from the authors' settings. ``progress(step, total,
    stats)`` is called after every vector step and at the end of every rollout. ``resume``:
    a checkpoint (``checkpoints/step_XXXXXX.zip``) to go on from, with its observation
    statistics and the reward log up to it (``steps`` counts from the first run's start).
    ``time_limit_s``: stop at the first rollout that would start after this much wall time.
    Writes into ``out`` the checkpoints, ``reward_log.csv``, ``reward_curve.png``, the
    Stable-Baselines3 log (``sb3/progress.csv``, TensorBoard events with ``tensorboard``),
    ``policy.onnx``, ``controller.yaml`` (a generic policy spec for ``sawbench simulate
    --controller``) and ``training.yaml``. Raises :class:`~sawbench.errors.NotAvailable`
    without the ``train`` extra and :class:`~sawbench.errors.ValidationError` on bad
    options, checkpoint or output folder.
    """
    require_training_extras()
    config = TrainConfig.build(hyperparameters, steps=steps, seed=seed, n_envs=n_envs, **options)
    out = Path(out)
    check_output_folder(out, force)
    if resume is not None:
        resume = Path(resume)
        if not resume.is_file() or resume.suffix != ".zip":
            raise ValidationError(f"--resume {resume}: expected a checkpoint file checkpoints/step_XXXXXX.zip")
    if tensorboard:
        import importlib.util
        if importlib.util.find_spec("tensorboard") is None:
            raise ValidationError("--tensorboard needs the tensorboard package (pip install tensorboard)")

    import torch

    torch.set_num_threads(config.torch_threads)
    import sawbench.envs  # noqa: F401  (registers sawbench/SaW-v0)

    from .export import export_actor, hidden_shape
    from .onnx_check import check_exported_actor
    from .ppo import TrainingCallback, build_model
    from .curve import plot_reward_curve
    from .spec import POLICY_FILE, SPEC_FILE, controller_spec, write_controller_spec
    from .vecenv import make_vec_env

    env_kwargs = {"robot": robot, "recipe": recipe, "reward": reward}
    stage = staging_folder(out)
    try:
        venv = make_vec_env(ENV_ID, config.n_envs, env_kwargs)
        template = venv.venv.controller_spec_template()
        model, stepped = build_model(venv, config, resume)
        if config.mirror_coef > 0:
            from ..envs.mirror import mirror_maps
            model.mirror_maps = mirror_maps(venv.venv.batch.robots[0].sim, template)
            model.mirror_normalizer = stepped if stepped is not venv else None
        from stable_baselines3.common.logger import configure
        model.set_logger(configure(str(stage / "sb3"), ["csv"] + (["tensorboard"] if tensorboard else [])))
        start_step = int(model.num_timesteps) if resume is not None else 0
        if resume is not None:
            _resumed_rows(resume, start_step, stage)
        callback = TrainingCallback(stage, config, progress, adapter=venv, time_limit_s=time_limit_s,
                                    start_step=start_step)
        load_before = _load_average()
        start, cpu_start = time.perf_counter(), time.process_time()
        model.learn(total_timesteps=max(1, config.steps - start_step), callback=callback,
                    reset_num_timesteps=resume is None)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
        compute = {"wall_time_s": round(wall, 1), "cpu_time_s": round(cpu, 1),
                   "load_average_1min": {"start": load_before, "end": _load_average()},
                   "stopped_by_time_limit": callback.stopped_by_time,
                   "resumed_from": None if resume is None else str(resume)}
        normalizer = stepped if stepped is not venv else None
        policy = export_actor(model, stage / POLICY_FILE, normalizer)
        check_exported_actor(model, normalizer, policy, venv)
        shape = hidden_shape(model)
        final_step = callback.trained_steps
        spec = controller_spec(template, shape, description=f"RecurrentPPO policy trained by sawbench train on "
                               f"{robot} with recipe {venv.venv.recipe.name} ({final_step} steps, seed {config.seed})",
                               version=f"sawbench {__version__} train step {final_step} seed {config.seed}")
        spec_path = write_controller_spec(stage / SPEC_FILE, spec, header=(
            f"Trained by: sawbench train {robot} --recipe {recipe} --steps {config.steps} --seed {config.seed} "
            f"--envs {config.n_envs}\npolicy.onnx is read relative to this file; docs/train.md describes it."))
        curve = plot_reward_curve(stage / "reward_log.csv", stage / "reward_curve.png",
                                  f"{robot}, recipe {venv.venv.recipe.name}: RecurrentPPO, {final_step} steps, seed {config.seed}")
        last = callback.rows[-1] if callback.rows else {}
        _write_run_file(stage / RUN_FILE, robot, recipe, reward, config, final_step, callback.episodes, compute, last)
        venv.close()
        write_manifest(stage, [p for p in stage.rglob("*") if p.is_file()], MANIFEST)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    swap_into_place(stage, out)
    moved = {p: out / p.relative_to(stage) for p in [policy, spec_path, curve, *callback.checkpoints]}
    return TrainResult(out=out, spec=moved[spec_path], policy=moved[policy], reward_log=out / "reward_log.csv",
                       curve=moved[curve], checkpoints=[moved[p] for p in callback.checkpoints], steps=final_step,
                       episodes=callback.episodes, wall_time_s=wall, cpu_time_s=cpu,
                       last=last)


def _write_run_file(path: Path, robot, recipe, reward, config: TrainConfig, steps: int, episodes: int,
                    compute: dict, last: dict) -> None:
    import sb3_contrib
    import stable_baselines3
    import torch

    doc = {"robot": robot, "recipe": recipe, "reward": reward or "the recipe's", "algorithm": "RecurrentPPO",
           "policy": "MlpLstmPolicy", "config": config.model_dump(), "steps": steps, "episodes": episodes,
           **compute, "steps_per_s": round(steps / compute["wall_time_s"], 1) if compute["wall_time_s"] else None,
           "last_rollout": last, "torch_threads": torch.get_num_threads(),
           "versions": {"sawbench": __version__, "torch": str(torch.__version__),
                        "stable_baselines3": str(stable_baselines3.__version__), "sb3_contrib": str(sb3_contrib.__version__),
                        "python": platform.python_version()},
           "machine": {"processor": platform.machine(), "cpus": _cpus()}}
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")


def _load_average() -> float | None:
    """The system's 1-minute load average (None where the system has none)."""
    import os

    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 0)
