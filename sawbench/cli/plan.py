"""``sawbench plan``: protocols x controllers -> campaign folder."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from ..campaign import plan_campaign


def register(app: typer.Typer) -> None:
    """Add the ``plan`` command."""

    @app.command()
    def plan(
        protocols: List[Path] = typer.Argument(..., help="Protocol YAML files (see protocols/)."),
        controller: List[str] = typer.Option(..., "--controller", "-c", help="Controller name; repeat for several."),
        out: Path = typer.Option(..., "--out", "-o", help="Campaign folder to write."),
        seed: int = typer.Option(0, help="Seed for random order and simulation variation."),
        robot: Optional[str] = typer.Option(None, help="Robot name, recorded in campaign.yaml."),
        operator: Optional[str] = typer.Option(None, help="Operator name, the default for records."),
        force: bool = typer.Option(False, "--force", help="Replace an existing campaign folder."),
    ):
        """Plan a campaign: schedule, printable trial sheets, results template and empty store.

        Example: `sawbench plan protocols/push.yaml --controller a --controller b --out out/c`
        """
        c = plan_campaign(protocols, controller, out, seed=seed, robot=robot, operator=operator, force=force)
        counts: dict[str, int] = {}
        for r in c.schedule:
            counts[r.test] = counts.get(r.test, 0) + 1
        typer.echo(f"planned campaign {c.campaign_id} in {out}: {len(c.schedule)} trials ("
                   + ", ".join(f"{k} {v}" for k, v in counts.items()) + ")")
        typer.echo(f"  schedule: {out / 'schedule.csv'}\n  sheets:   {out / 'sheets'}\n  results:  {out / 'results.csv'}")
