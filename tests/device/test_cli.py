"""``sawbench device`` commands, thin over the library."""
from __future__ import annotations

import json
import re

import pytest
from typer.testing import CliRunner

from sawbench.cli import device

runner = CliRunner()


@pytest.mark.parametrize("command", [[], ["ports"], ["info"], ["status"], ["arm"], ["disarm"], ["fire"], ["emulate"]])
def test_every_help_has_an_example(command):
    result = runner.invoke(device.app, [*command, "--help"])
    assert result.exit_code == 0
    assert "Example" in result.output and "sawbench device" in result.output


def test_ports_lists_without_error():
    result = runner.invoke(device.app, ["ports", "--json"])
    assert result.exit_code == 0
    assert isinstance(json.loads(result.output), list)


def test_fire_with_arm(emulated_device):
    result = runner.invoke(device.app, ["fire", "--port", emulated_device, "--duration-ms", "300", "--arm", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    # exactly 300 timer ticks; the edge-to-edge time has the timer's 4 us resolution
    assert data["ticks"] == 300 and abs(data["edge_interval_ms"] - 300.0) <= 0.02 and data["abort"] is None
    assert data["measured_duration_ms"] is None and "load cell" in data["not_measured_reason"]


def test_fire_text_and_status(emulated_device):
    result = runner.invoke(device.app, ["fire", "-p", emulated_device, "-d", "200", "--arm"])
    assert result.exit_code == 0, result.output
    found = re.search(r"requested 200 ms, MCU edge interval (\d+\.\d+) ms \(200 ticks\)", result.output)
    assert found and abs(float(found.group(1)) - 200.0) <= 0.02, result.output
    assert "not measured: no live load cell" in result.output
    status = runner.invoke(device.app, ["status", "-p", emulated_device, "--json"])
    assert json.loads(status.output)["fires"] == 1


def test_errors_reach_main_as_exit_code_2(emulated_device, capsys):
    from sawbench.cli.main import main

    with pytest.raises(SystemExit) as unarmed:
        main(["device", "fire", "--port", emulated_device, "--duration-ms", "300"])
    assert unarmed.value.code == 2
    assert "NOT_ARMED" in capsys.readouterr().err
    with pytest.raises(SystemExit) as missing:
        main(["device", "status", "--port", "/dev/no-such-port-sawbench"])
    assert missing.value.code == 2
