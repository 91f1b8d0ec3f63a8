"""``sawbench export``: records as CSV, Parquet or JSON Lines."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    """Add the ``export`` command."""

    @app.command()
    def export(campaign_dir: Path = typer.Argument(..., help="Campaign folder."),
               format: str = typer.Option("csv", "--format", "-f", help="csv, parquet or jsonl."),
               out: Optional[Path] = typer.Option(None, "--out", "-o", help="Output file (default: in the campaign)."),
               all_versions: bool = typer.Option(False, "--all-versions", help="Every version, not only current."),
               overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing output file (never "
                                                                         "one of the campaign's own files).")):
        """Export the records: the schedule joined with each trial's current record (or every version).

        Example: `sawbench export out/c --format parquet`
        """
        from ..records.progress import export_records  # pandas: only when exporting
        path = export_records(campaign_dir, format, out, all_versions, overwrite=overwrite)
        typer.echo(f"wrote {path}")
