"""``sawbench train``: a recurrent PPO policy trained on ``sawbench/SaW-v0``, ready for ``simulate``."""
from __future__ import annotations

import contextlib
import sys
import time
from pathlib import Path
from typing import Iterator, Optional

import typer


def rollout_line(step: int, total: int, stats: dict, started: float) -> str:
    """One rollout's progress as a line of text (for a log that is not a terminal)."""
    elapsed = time.perf_counter() - started
    rate = step / elapsed if elapsed > 0 else 0.0
    left = (total - step) / rate if rate > 0 and total > step else 0.0
    reward, length = stats.get("episode_reward_mean"), stats.get("episode_length_mean")
    episodes = (f"episode reward {reward:.2f}, length {length:.0f}" if reward is not None
                else "no episode ended in this rollout")
    return (f"train: {step}/{total} steps ({100 * step / max(total, 1):.0f} %), {rate:.0f} steps/s, "
            f"{episodes}, reward per step {stats.get('reward_mean') or 0:.3f}, {elapsed:.0f} s elapsed, "
            f"about {left:.0f} s left")


@contextlib.contextmanager
def training_progress(enabled: bool, total: int) -> Iterator[object]:
    """The progress of a run as a ``progress(step, total, stats)`` callback (None when off): a
    rich bar on a terminal (steps, and the last rollout's mean episode reward and length as
    soon as that rollout ends), else one line on stderr at the end of every rollout."""
    if not enabled:
        yield None
        return
    started = time.perf_counter()
    if not sys.stderr.isatty():
        def line(step: int, total: int, stats: dict) -> None:
            if stats.get("rollout_end"):
                print(rollout_line(step, total, stats, started), file=sys.stderr, flush=True)
        yield line
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(TextColumn("training"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[stats]}"),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=Console(stderr=True)) as bar:
        task = bar.add_task("steps", total=total, stats="first rollout")

        def update(step: int, total: int, stats: dict) -> None:
            if stats.get("rollout_end"):
                reward, length = stats.get("episode_reward_mean"), stats.get("episode_length_mean")
                text = (f"last rollout: episode reward {reward:.2f}, length {length:.0f}" if reward is not None
                        else "last rollout: no episode ended")
                bar.update(task, completed=step, total=total, stats=text)
            else:
                bar.update(task, completed=step, total=total)

        yield update


def register(app: typer.Typer) -> None:
    """Add the ``train`` command."""

    @app.command()
    def train(
        robot: str = typer.Argument(..., metavar="ROBOT", help="Robot profile name (e.g. default-biped)."),
        recipe: str = typer.Option("sc", "--recipe", metavar="NAME|FILE",
                                   help="Training recipe: sc, sc_pp, clock or a recipe YAML file."),
        steps: int = typer.Option(..., "--steps", min=1, metavar="N",
                                  help="Environment steps to train for (over all envs)."),
        out: Path = typer.Option(..., "--out", "-o", metavar="DIR",
                                 help="Output folder (new, or a previous run with --force)."),
        seed: int = typer.Option(0, "--seed", min=0, metavar="N", help="Seed of the networks and the envs."),
        envs: int = typer.Option(16, "--envs", min=1, metavar="N",
                                 help="Environments stepped together as one batch."),
        reward: Optional[str] = typer.Option(None, "--reward", metavar="FILE",
                                             help="RewardSpec YAML (default: the recipe's)."),
        hyperparameters: str = typer.Option("default", "--hyperparameters", metavar="SET",
                                            help="default, or authors (experiment.info's PPO settings)."),
        n_steps: Optional[int] = typer.Option(None, "--rollout-steps", metavar="N",
                                              help="Steps per environment per rollout (128)."),
        batch_size: Optional[int] = typer.Option(None, "--batch-size", metavar="N",
                                                 help="Steps per minibatch (512)."),
        n_epochs: Optional[int] = typer.Option(None, "--epochs", metavar="N", help="Passes over each rollout (4)."),
        mirror: Optional[float] = typer.Option(None, "--mirror", metavar="W",
                                               help="Weight of the mirror loss (default 0: none)."),
        checkpoint_every: Optional[int] = typer.Option(None, "--checkpoint-every", metavar="N",
                                                       help="Steps between checkpoints (a tenth of the run)."),
        resume: Optional[Path] = typer.Option(None, "--resume", metavar="ZIP",
                                              help="Go on from a checkpoint zip of a run."),
        time_limit: Optional[float] = typer.Option(None, "--time-limit", metavar="MIN",
                                                   help="Stop after this many minutes (whole rollouts)."),
        tensorboard: bool = typer.Option(False, "--tensorboard", metavar="",
                                         help="Also write TensorBoard logs (needs tensorboard)."),
        force: bool = typer.Option(False, "--force", metavar="", help="Replace a previous run in --out."),
        progress: bool = typer.Option(True, "--progress/--no-progress", metavar="",
                                      help="Progress: a bar, or a line per rollout in a log."),
    ):
        """Train a recurrent (LSTM) PPO policy on the Gymnasium environment `sawbench/SaW-v0`.

        Writes into `--out`: `checkpoints/step_XXXXXX.zip`, `reward_log.csv`,
        `reward_curve.png`, `sb3/progress.csv`, `policy.onnx` (the deterministic actor)
        and `controller.yaml`, a policy spec that `sawbench simulate --controller` loads
        (docs/train.md). Needs the `train` extra (`pip install 'sawbench[train]'`).

        Example: `sawbench train default-biped --recipe sc --steps 200000 --out out/p`,
        then `sawbench simulate protocols/velocity.yaml --robot default-biped
        --controller out/p/controller.yaml --out out/sim`
        """
        from ..train import require_training_extras, train_policy

        require_training_extras()
        with training_progress(progress, steps) as bar:
            result = train_policy(robot, recipe, steps, out, seed=seed, n_envs=envs, progress=bar, reward=reward,
                                  force=force, resume=resume, hyperparameters=hyperparameters,
                                  time_limit_s=None if time_limit is None else 60.0 * time_limit,
                                  tensorboard=tensorboard, n_steps=n_steps, batch_size=batch_size,
                                  n_epochs=n_epochs, mirror_coef=mirror, checkpoint_every=checkpoint_every)
        last = result.last
        reached = (f"last rollout: episode reward {last['episode_reward_mean']:.2f}, length "
                   f"{last['episode_length_mean']:.0f} steps" if last.get("episode_reward_mean") is not None
                   else "no episode finished in the last rollout")
        typer.echo(f"trained {result.steps} steps ({result.episodes} episodes) in {result.wall_time_s:.0f} s "
                   f"({result.steps_per_s:.0f} steps/s, {result.cpu_time_s:.0f} s of CPU); {reached}")
        typer.echo(f"  controller: {result.spec}")
        typer.echo(f"  curve:      {result.curve}")
        typer.echo(f"  next: sawbench simulate protocols/velocity.yaml --robot {robot} --controller {result.spec} "
                   "--out SIM_DIR")
