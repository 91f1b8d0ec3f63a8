"""Every ``--help`` as a newcomer meets it in an 80-column terminal.

Each command and sub-command's help, rendered at 80 columns, fits them (no line longer, no
option name or help text cut with an ellipsis), shows no type beside a flag (no ``<bool>``)
and has an example. The commands are found by walking the command tree, so a new command is
checked without being listed here.
"""
from __future__ import annotations

import click
import pytest
import typer
from typer.testing import CliRunner

from sawbench.cli.main import app

runner = CliRunner()


def _paths(command: click.Command, path: tuple[str, ...] = ()):
    yield path
    for name, sub in sorted(getattr(command, "commands", {}).items()):
        yield from _paths(sub, path + (name,))


PATHS = list(_paths(typer.main.get_command(app)))


def test_the_walk_finds_the_commands():
    names = {" ".join(p) for p in PATHS}
    assert {"plan", "record", "report", "simulate", "serve", "train", "demo", "device fire", "device tare"} <= names


@pytest.mark.parametrize("path", PATHS, ids=lambda p: " ".join(p) or "sawbench")
def test_help_fits_80_columns_and_shows_no_flag_type(path):
    result = runner.invoke(app, [*path, "--help"], terminal_width=80, env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert [ln for ln in lines if len(ln) > 80] == []
    assert [ln for ln in lines if "…" in ln] == []  # rich cuts what does not fit with an ellipsis
    assert [ln for ln in lines if "<bool>" in ln] == []
    assert "--help" in result.output
    if path and path != ("device",):
        assert "Example" in result.output or "example" in result.output, "no example in " + " ".join(path)
