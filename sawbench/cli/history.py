"""``sawbench history``: every version of a trial's record."""
from __future__ import annotations

from pathlib import Path

import typer
from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

from ..campaign import load_campaign
from ..records import Store
from ..records.history import HISTORY_COLUMNS, history_rows


def history_table(trial_id: str, rows: list[dict[str, str]]) -> Table:
    """The versions as a table; long cells wrap (nothing is cut off), empty columns are left out."""
    t = Table(title=Text(trial_id), title_justify="left", box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False,
              padding=(0, 1))
    columns = [c for c in HISTORY_COLUMNS if any(r[c] for r in rows)]
    # an outcome line (``steps_taken=2``) stays whole unless it is very long
    outcome_width = min(32, max((len(line) for r in rows for line in r["outcome"].splitlines()), default=0))
    for c in columns:
        t.add_column("recorded (local time)" if c == "recorded" else ("v" if c == "version" else c),
                     overflow="fold", no_wrap=c in ("version", "recorded", "status"),
                     min_width=outcome_width if c == "outcome" else None)
    for r in rows:
        t.add_row(*[Text(r[c]) for c in columns])  # stored text as text: never markup, never a hidden link
    return t


def register(app: typer.Typer) -> None:
    """Add the ``history`` command."""

    @app.command()
    def history(campaign_dir: Path = typer.Argument(..., help="Campaign folder."),
                trial_id: str = typer.Argument(..., help="Trial id."),
                as_json: bool = typer.Option(False, "--json", help="One JSON record per line, as stored "
                                                                   "(times in UTC).")):
        """Show every version of a trial's record, oldest first (corrections never overwrite),
        as a table in local time; `--json` prints the stored records instead.

        Example: `sawbench history out/c push-a-+x-79N-200ms-r1`
        """
        campaign = load_campaign(campaign_dir)
        campaign.trial(trial_id)
        with Store.open(campaign_dir, read_only=True, campaign_id=campaign.campaign_id) as store:
            versions = store.history(trial_id)
        if not versions:  # under --json on stderr: stdout holds records only
            typer.echo(f"{trial_id}: no record yet (pending)", err=as_json)
            return
        if as_json:
            for r in versions:
                typer.echo(r.model_dump_json())
            return
        Console().print(history_table(trial_id, history_rows(versions)))
