"""``sawbench status``: progress of a campaign."""
from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from ..records.progress import progress_table


def register(app: typer.Typer) -> None:
    """Add the ``status`` command."""

    @app.command()
    def status(campaign_dir: Path = typer.Argument(..., help="Campaign folder.")):
        """Progress per test and controller: done, pending, not run (stop rule), aborted, invalid.

        Example: `sawbench status out/c`
        """
        table = progress_table(campaign_dir)
        t = Table(title=f"campaign {campaign_dir}")
        for c in table.columns:
            t.add_column(str(c).replace("_", " "), justify="left" if c in ("test", "controller") else "right")
        for row in table.itertuples(index=False):
            t.add_row(*[str(v) for v in row])
        Console().print(t)
