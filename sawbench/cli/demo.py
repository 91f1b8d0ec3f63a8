"""``sawbench demo``: the whole pipeline on the embedded default robot, two controllers compared."""
from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    """Add the ``demo`` command."""

    @app.command()
    def demo(out: Path = typer.Option(Path("demo"), "--out", "-o", help="Folder for the campaign and the report."),
             workers: int = typer.Option(2, "--workers", "-j", min=1, help="Local worker processes."),
             seed: int = typer.Option(0, help="Campaign seed."),
             force: bool = typer.Option(False, "--force", help="Start again (the old campaign is kept, renamed) instead of resuming.")):
        """Plan the demo campaign (push, rotation, velocity, energy) for two configurations of the
        embedded default biped's controller, simulate it and write the report comparing them.

        base: 0.40 s steps and a push-recovery step; quick: 0.36 s steps, ankles and hips
        only. Running it again resumes.

        Example: `sawbench demo --out demo --workers 2`
        """
        from ..demo import run_demo
        from .simulate import progress_bar
        with progress_bar() as bar:
            result = run_demo(out, workers=workers, seed=seed, force=force, progress=bar)
        pairs = ", ".join(f"{name} = {spec}" for name, spec in (result.controllers or {}).items())
        typer.echo(f"campaign: {result.campaign_dir} ({result.trials_run} trials simulated; controllers {pairs})")
        skipped = result.trials_not_run
        typer.echo(f"          {skipped} trial{'' if skipped == 1 else 's'} not run by the stop rule")
        typer.echo(f"report:   {result.report_html}")
        from ..report.render.terminal import print_verdict_from_summary
        print_verdict_from_summary(result.report_dir / "summary.json")
