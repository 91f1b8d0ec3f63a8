"""``sawbench validate``: check protocol files."""
from __future__ import annotations

from pathlib import Path
from typing import List

import typer

from ..errors import SawbenchError, ValidationError
from ..protocols import load_protocol


def register(app: typer.Typer) -> None:
    """Add the ``validate`` command."""

    @app.command()
    def validate(files: List[Path] = typer.Argument(..., help="Protocol YAML files.")):
        """Check protocol files; print every problem with file, line and field (exit 2 if any).

        Example: `sawbench validate protocols/push.yaml`
        """
        failures = []
        for f in files:
            try:
                p = load_protocol(f)
                typer.echo(f"{f}: ok ({p.test} protocol {p.name!r})")
            except SawbenchError as exc:
                failures.append(str(exc))
        if failures:
            raise ValidationError("\n".join(failures))
