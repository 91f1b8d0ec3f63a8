"""``sawbench history``: every version of a trial's record."""
from __future__ import annotations

import json
from pathlib import Path

import typer

from ..campaign import load_campaign
from ..records import Store


def register(app: typer.Typer) -> None:
    """Add the ``history`` command."""

    @app.command()
    def history(campaign_dir: Path = typer.Argument(..., help="Campaign folder."),
                trial_id: str = typer.Argument(..., help="Trial id."),
                as_json: bool = typer.Option(False, "--json", help="One JSON record per line.")):
        """Show every version of a trial's record, oldest first (corrections never overwrite).

        Example: `sawbench history out/c push-a-+x-79N-200ms-r1`
        """
        campaign = load_campaign(campaign_dir)
        campaign.trial(trial_id)
        with Store.open(campaign_dir) as store:
            versions = store.history(trial_id)
        if not versions:
            typer.echo(f"{trial_id}: no record yet (pending)")
            return
        for r in versions:
            if as_json:
                typer.echo(r.model_dump_json())
                continue
            fields = {k: v for k, v in r.model_dump(mode="json").items()
                      if k not in ("campaign_id", "trial_id", "schema_version", "protocol_hash", "sawbench_version")
                      and v not in (None, "")}
            typer.echo(f"v{r.version} {r.recorded_at.isoformat(timespec='seconds')} {json.dumps(fields)}")
