"""`sawbench validate` of a search protocol counts both plans: the hardware grid and the simulated search."""
from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from sawbench.cli.main import app

PROTOCOLS = Path(__file__).resolve().parents[2] / "protocols"


def test_validate_counts_the_grid_and_the_search():
    result = CliRunner().invoke(app, ["validate", str(PROTOCOLS / "push-search.yaml")])
    assert result.exit_code == 0, result.output
    # the grid: 4 directions x 6 forces x 4 durations x 5 trials; the search: 4 x 4 x a budget of 7
    assert "480 trials per controller on hardware (the grid)" in result.output
    assert "in simulation the search: at most 112" in result.output


def test_validate_of_a_grid_protocol_says_nothing_of_a_search():
    result = CliRunner().invoke(app, ["validate", str(PROTOCOLS / "push.yaml")])
    assert result.exit_code == 0 and "480 trials per controller)" in result.output and "search" not in result.output
