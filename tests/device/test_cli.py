"""``sawbench device`` commands, thin over the library."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from sawbench.cli import device

from .conftest import LIVENESS_S

runner = CliRunner()
COMMANDS = [[], ["ports"], ["info"], ["status"], ["arm"], ["disarm"], ["tare"], ["calibrate"], ["fire"], ["pulls"],
            ["emulate"]]


def invoke(*args: str):
    """A command against the emulator, with the liveness timeout (the board answers long before)."""
    return runner.invoke(device.app, [*args, "--timeout", str(LIVENESS_S)] if args[0] not in ("pulls",) else args)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_help_has_an_example(command):
    result = runner.invoke(device.app, [*command, "--help"], terminal_width=80)
    assert result.exit_code == 0
    assert "Example" in result.output and "sawbench device" in result.output


def test_help_is_true_to_the_protocol():
    disarm = runner.invoke(device.app, ["disarm", "--help"], terminal_width=200).output
    assert "acknowledges" not in disarm and "OFF and ON" in " ".join(disarm.split())
    timeout = " ".join(runner.invoke(device.app, ["status", "--help"], terminal_width=200).output.split())
    assert "handshake" in timeout
    for cmd in device.app.registered_commands:
        doc = cmd.callback.__doc__
        for line in doc.splitlines():
            if "Example:" in line:
                assert len(line.strip()) <= 80, line


def test_ports_lists_without_error():
    result = runner.invoke(device.app, ["ports", "--json"])
    assert result.exit_code == 0
    assert isinstance(json.loads(result.stdout), list)


def test_a_device_command_imports_only_what_it_uses():
    code = ("import sys, runpy; sys.argv = ['sawbench', 'device', 'ports']; "
            "import sawbench.cli.main as m; m.main(); "
            "print(sorted(k for k in sys.modules if k.startswith('sawbench') or k.split('.')[0] in "
            "('numpy', 'pandas', 'matplotlib', 'mujoco', 'scipy', 'yaml', 'jinja2', 'rosbags')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    loaded = eval(out.stdout.strip().splitlines()[-1])
    # (typer itself imports pydantic when it runs a command)
    assert not [m for m in loaded if not m.startswith("sawbench")], loaded  # no numpy, pandas, ...
    assert {m.rsplit(".", 1)[0] for m in loaded if m.count(".") > 1} <= {"sawbench.cli", "sawbench.device"}, loaded


def test_timeout_governs_the_handshake():
    master, slave = os.openpty()  # a serial port that never answers
    try:
        result = runner.invoke(device.app, ["info", "--port", os.ttyname(slave), "--timeout", "0.4"])
    finally:
        os.close(master)
        os.close(slave)
    assert result.exit_code != 0
    assert "within 0.4 s" in str(result.exception)


def test_fire_with_arm(emulated_device):
    result = invoke("fire", "--port", emulated_device, "--duration-ms", "300", "--arm", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    # exactly 300 timer ticks; the edge-to-edge time has the timer's 4 us resolution
    assert data["ticks"] == 300 and abs(data["edge_interval_ms"] - 300.0) <= 0.02 and data["abort"] is None
    assert data["measured_duration_ms"] is None and "load cell" in data["not_measured_reason"]


def test_fire_text_and_status(emulated_device):
    result = invoke("fire", "-p", emulated_device, "-d", "200", "--arm")
    assert result.exit_code == 0, result.output
    found = re.search(r"requested 200 ms, MCU edge interval (\d+\.\d+) ms \(200 ticks\)", result.output)
    assert found and abs(float(found.group(1)) - 200.0) <= 0.02, result.output
    assert "not measured: no live load cell" in result.output
    status = invoke("status", "-p", emulated_device, "--json")
    assert json.loads(status.stdout)["fires"] == 1


def test_errors_reach_main_as_exit_code_2(emulated_device, capsys):
    from sawbench.cli.main import main

    with pytest.raises(SystemExit) as unarmed:
        main(["device", "fire", "--port", emulated_device, "--duration-ms", "300", "--timeout", str(LIVENESS_S)])
    assert unarmed.value.code == 2
    assert "NOT_ARMED" in capsys.readouterr().err
    with pytest.raises(SystemExit) as missing:
        main(["device", "status", "--port", "/dev/no-such-port-sawbench"])
    assert missing.value.code == 2


def test_tare_calibrate_and_info(emulator_hx711):
    """``sawbench device calibrate`` as a person runs it: Enter with the rope slack, hang the mass,
    Enter. The program is driven through its prompts, the mass hung in between."""
    emu = emulator_hx711
    uncal = invoke("info", "--port", emu.port, "--json")
    assert json.loads(uncal.stdout)["counts_per_newton"] is None
    tared = invoke("tare", "--port", emu.port)
    assert tared.exit_code == 0 and "reads 0.00 N" in tared.output and "NOT calibrated" in tared.output
    proc = subprocess.Popen([sys.executable, "-m", "sawbench.cli.main", "device", "calibrate", "--port", emu.port,
                             "--known-mass", "10", "--timeout", str(LIVENESS_S), "--json"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        def prompt_says(text):
            seen = ""
            while text not in seen:
                ch = proc.stderr.read(1)
                assert ch, f"the command ended before asking {text!r}: {seen!r}"
                seen += ch
        prompt_says("Take every load off")
        proc.stdin.write("\n")
        proc.stdin.flush()
        prompt_says("Hang the 10 kg mass")
        emu.hang(98.0665)  # 10 kg; the bridge's HX711 gives 1000 counts per newton
        emu.wait_sim(100)
        proc.stdin.write("\n")
        proc.stdin.flush()
        out, err = proc.communicate(timeout=LIVENESS_S)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    result = json.loads(out)
    assert result["counts_per_newton"] == 1000  # 98 066 counts / 98.0665 N
    assert result["counts"] == pytest.approx(98066, abs=1)
    assert result["force_n"] == pytest.approx(98.0665, abs=0.01) and abs(result["error_n"]) < 0.01
    info = json.loads(invoke("info", "--port", emu.port, "--json").stdout)
    assert info["calibrated"] and info["counts_per_newton"] == 1000


def test_calibrate_refuses_a_mass_that_is_not_hung(emulator_hx711):
    result = runner.invoke(device.app, ["calibrate", "--port", emulator_hx711.port, "--known-mass", "10",
                                        "--timeout", str(LIVENESS_S)], input="\n\n")
    assert result.exit_code != 0
    assert "is the mass on the load cell" in str(result.exception)
    assert json.loads(invoke("info", "--port", emulator_hx711.port, "--json").stdout)["counts_per_newton"] is None


def test_pulls_lists_the_orphan_pulls(tmp_path):
    from sawbench.campaign import plan_campaign
    from sawbench.store import Store

    p = tmp_path / "p.yaml"
    p.write_text('test: push\ndirections: ["+x"]\nforces: [{mass_kg: 8}]\ndurations_ms: [300]\ntrials_per_condition: 1\n')
    campaign = plan_campaign([p], ["a"], tmp_path / "c")
    assert "no orphan pulls" in runner.invoke(device.app, ["pulls", str(campaign.path)]).output
    with Store.open(campaign.path) as st:
        st.add_orphan_pull("push-a-+x-78.45N-300ms-r1", {"seq": 4, "fired_at": "2026-01-02T03:04:05.000+00:00",
                                                          "record": {"commanded_duration_ms": 300.0,
                                                                     "measured_force_n": 78.4}},
                           "the trial was left pending")
    text = runner.invoke(device.app, ["pulls", str(campaign.path)]).output
    assert "2026-01-02T03:04:05" in text and "fire #4" in text and "78.40 N" in text and "left pending" in text
    data = json.loads(runner.invoke(device.app, ["pulls", str(campaign.path), "--json"]).stdout)
    assert data[0]["pull"]["seq"] == 4 and data[0]["trial_id"] == "push-a-+x-78.45N-300ms-r1"
