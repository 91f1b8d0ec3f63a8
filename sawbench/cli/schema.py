"""``sawbench schema``: the JSON Schema of protocol files, for editors."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from ..outputs import check_output
from ..protocols import protocol_json_schema


def register(app: typer.Typer) -> None:
    """Add the ``schema`` command."""

    @app.command()
    def schema(out: Optional[Path] = typer.Option(None, "--out", "-o", help="Write to this file instead of stdout."),
               overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing --out file.")):
        """Write the JSON Schema of protocol files (for yaml-language-server and other editors).

        Example: `sawbench schema --out sawbench-protocol.schema.json`
        """
        text = json.dumps(protocol_json_schema(), indent=2) + "\n"
        if out:
            check_output(out, overwrite=overwrite)
            tmp = out.with_name(out.name + ".part")
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(out)
            typer.echo(f"wrote {out}")
        else:
            typer.echo(text, nl=False)
