"""``sawbench schema``: the JSON Schema of protocol files, for editors."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from ..protocols import protocol_json_schema


def register(app: typer.Typer) -> None:
    """Add the ``schema`` command."""

    @app.command()
    def schema(out: Optional[Path] = typer.Option(None, "--out", "-o", help="Write to this file instead of stdout.")):
        """Write the JSON Schema of protocol files (for yaml-language-server and other editors).

        Example: `sawbench schema --out sawbench-protocol.schema.json`
        """
        text = json.dumps(protocol_json_schema(), indent=2) + "\n"
        if out:
            out.write_text(text, encoding="utf-8")
            typer.echo(f"wrote {out}")
        else:
            typer.echo(text, nl=False)
