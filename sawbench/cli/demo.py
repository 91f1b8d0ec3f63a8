"""``sawbench demo``: the whole pipeline on the embedded default robot."""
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
        """Plan the demo campaign (push, rotation, velocity, energy), simulate it on the embedded default
        biped and its controller, and write the report. Running it again resumes.

        Example: `sawbench demo --out demo --workers 2`
        """
        from ..demo import run_demo
        result = run_demo(out, workers=workers, seed=seed, force=force)
        typer.echo(f"campaign: {result.campaign_dir} ({result.trials_run} trials simulated)")
        typer.echo(f"report:   {result.report_html}")
