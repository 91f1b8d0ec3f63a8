"""``sawbench train``: a recurrent PPO policy trained on ``sawbench/SaW-v0``, ready for ``simulate``."""
from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Iterator, Optional

import typer


@contextlib.contextmanager
def training_progress(enabled: bool, total: int) -> Iterator[object]:
    """A rich progress bar on stderr (steps, last mean episode reward and length) as a
    ``progress(step, total, stats)`` callback; None when off."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(TextColumn("training"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[stats]}"),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=Console(stderr=True)) as bar:
        task = bar.add_task("steps", total=total, stats="")

        def update(step: int, total: int, stats: dict) -> None:
            reward, length = stats.get("episode_reward_mean"), stats.get("episode_length_mean")
            text = f"episode reward {reward:.2f}, length {length:.0f}" if reward is not None else "no episode yet"
            bar.update(task, completed=step, total=total, stats=text)

        yield update


def register(app: typer.Typer) -> None:
    """Add the ``train`` command."""

    @app.command()
    def train(
        robot: str = typer.Argument(..., help="Robot profile name (e.g. default-biped)."),
        recipe: str = typer.Option("sc", "--recipe", help="Training recipe: sc, sc_pp or a recipe YAML file."),
        steps: int = typer.Option(..., "--steps", min=1, help="Environment steps to train for (over all envs)."),
        out: Path = typer.Option(..., "--out", "-o", help="Output folder (must be new, or a previous run with --force)."),
        seed: int = typer.Option(0, "--seed", min=0, help="Seed of the networks and the environments."),
        envs: int = typer.Option(4, "--envs", min=1, help="Environments stepped together (one process)."),
        reward: Optional[str] = typer.Option(None, "--reward", help="RewardSpec YAML (default: the recipe's)."),
        n_steps: Optional[int] = typer.Option(None, "--rollout-steps", help="Steps per environment per rollout (256)."),
        batch_size: Optional[int] = typer.Option(None, "--batch-size", help="Steps per minibatch (256)."),
        n_epochs: Optional[int] = typer.Option(None, "--epochs", help="Passes over each rollout (5)."),
        checkpoint_every: Optional[int] = typer.Option(None, "--checkpoint-every",
                                                       help="Steps between checkpoints (a tenth of the run)."),
        force: bool = typer.Option(False, "--force", help="Replace a previous training run in --out."),
        progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar."),
    ):
        """Train a recurrent (LSTM) PPO policy on the Gymnasium environment `sawbench/SaW-v0`.

        Writes into `--out`: `checkpoints/step_XXXXXX.zip`, `reward_log.csv`, `reward_curve.png`,
        `policy.onnx` (the deterministic actor) and `controller.yaml`, a policy spec that
        `sawbench simulate --controller` loads (docs/train.md). Needs the `train` extra
        (`pip install 'sawbench[train]'`).

        Example: `sawbench train default-biped --recipe sc --steps 200000 --out out/policy`, then
        `sawbench simulate protocols/velocity.yaml --robot default-biped --controller out/policy/controller.yaml
        --out out/sim`
        """
        from ..train import require_training_extras, train_policy

        require_training_extras()
        with training_progress(progress, steps) as bar:
            result = train_policy(robot, recipe, steps, out, seed=seed, n_envs=envs, progress=bar, reward=reward,
                                  force=force, n_steps=n_steps, batch_size=batch_size, n_epochs=n_epochs,
                                  checkpoint_every=checkpoint_every)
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
