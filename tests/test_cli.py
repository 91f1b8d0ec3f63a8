"""CLI wiring: each command reaches its library function; errors exit 2 with a clear message."""
from __future__ import annotations

import json
import re

import pytest
from typer.testing import CliRunner

from cli_run import run_cli
from paths import PROTOCOLS
from sawbench.cli.main import app

runner = CliRunner()


_main = run_cli


def _commands() -> list[str]:
    """Every command of the CLI (from the app itself, so a new command is checked too), groups aside."""
    import click
    import typer.main
    group = typer.main.get_command(app)
    return sorted(name for name, cmd in group.commands.items() if not isinstance(cmd, click.Group))


def test_the_command_list_is_complete():
    assert {"plan", "validate", "record", "report", "simulate", "serve", "demo", "trace", "train"} <= set(_commands())


@pytest.mark.parametrize("command", _commands())
def test_every_command_has_help_with_an_example(command):
    result = runner.invoke(app, [command, "--help"])
    assert result.exit_code == 0, result.output
    assert "Example" in result.output and f"sawbench {command}" in result.output


def test_device_group_help():
    result = runner.invoke(app, ["device", "--help"])
    assert result.exit_code == 0 and "fire" in result.output and "ports" in result.output


def test_plan_writes_the_folder(tmp_path, capsys):
    code, out, _ = _main(["plan", str(PROTOCOLS / "push.yaml"), "-c", "a", "-c", "b", "--out", str(tmp_path / "c")],
                         capsys)
    assert code == 0 and "960 trials" in out
    for name in ("campaign.yaml", "schedule.csv", "results.csv", "store.sqlite", "sheets/push-a.html"):
        assert (tmp_path / "c" / name).exists()
    code, _, err = _main(["plan", str(PROTOCOLS / "push.yaml"), "-c", "a", "--out", str(tmp_path / "c")], capsys)
    assert code == 2 and "--force" in err


def test_validate_exits_2_and_names_the_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("test: push\nforces:\n  - force_n: 79\n  - force_n: -3\ndurations_ms: [200]\n")
    code, _, err = _main(["validate", str(bad)], capsys)
    assert code == 2
    assert f"{bad}:4: forces.1.force_n" in err.replace("\n", "")
    code, out, _ = _main(["validate", str(PROTOCOLS / "push.yaml"), str(PROTOCOLS / "rotation.yaml")], capsys)
    assert code == 0 and out.count(": ok") == 2


def test_plan_validates_before_writing(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("test: rotation\ndurations_s: [1, 5, 30000]\n")
    code, _, err = _main(["plan", str(bad), "-c", "a", "--out", str(tmp_path / "c")], capsys)
    assert code == 2 and "looks like milliseconds" in err
    assert not (tmp_path / "c").exists()


def test_schema_is_json(tmp_path, capsys):
    code, out, _ = _main(["schema"], capsys)
    assert code == 0 and "force_n" in json.dumps(json.loads(out))
    code, _, _ = _main(["schema", "--out", str(tmp_path / "s.json")], capsys)
    assert json.loads((tmp_path / "s.json").read_text())["title"] == "sawbench protocol"


def test_record_status_history_export(small_campaign, capsys):
    d = str(small_campaign.path)
    code, out, _ = _main(["record", d, "-t", "push-a-+x-79N-200ms-r1", "--set", "fell=yes"], capsys)
    assert code == 0 and "not run: push-a-+x-79N-200ms-r2" in out and "push-a-+x-79N-200ms-r3" in out
    code, _, err = _main(["record", d, "-t", "push-a-+x-79N-200ms-r1", "--set", "fell"], capsys)
    assert code == 2 and "FIELD=VALUE" in err
    code, out, _ = _main(["status", d], capsys)
    row_a = next(line for line in out.split("push:", 1)[1].splitlines() if line.startswith("a "))
    # done 1, pending 21, not run 2 (the stop rule), aborted 0, invalid 0, total 24, falls 1
    assert [int(x) for x in re.findall(r"\b\d+\b", row_a)] == [1, 21, 2, 0, 0, 24, 1]
    code, out, _ = _main(["history", d, "push-a-+x-79N-200ms-r1", "--json"], capsys)
    assert json.loads(out.splitlines()[0])["fell"] is True
    for fmt in ("csv", "parquet", "jsonl"):
        code, out, _ = _main(["export", d, "--format", fmt], capsys)
        assert code == 0 and (small_campaign.path / f"records.{fmt}").exists()
    code, _, err = _main(["export", d, "--format", "xls"], capsys)
    assert code == 2 and "csv, parquet, jsonl" in err


def test_unknown_campaign_folder(tmp_path, capsys):
    code, _, err = _main(["status", str(tmp_path)], capsys)
    assert code == 2 and "not a campaign folder" in err


@pytest.mark.parametrize("argv, needle", [
    (["plan", "protocols/push.yaml", "--out", "q"], "Missing option"),
    (["status", "--bogus"], "No such option"),
    (["simulate", "x", "--workers", "0"], "--workers"),
])
def test_usage_errors_exit_2_without_a_traceback(argv, needle, capsys):
    code, _, err = _main(argv, capsys)
    assert code == 2
    assert needle in err and "Traceback" not in err


def test_file_system_errors_are_messages(small_campaign, tmp_path, capsys):
    code, _, err = _main(["export", str(small_campaign.path), "--out", str(tmp_path / "no" / "such" / "x.csv")],
                         capsys)
    assert code == 2 and "non-existent directory" in err and "Traceback" not in err
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "campaign.yaml").write_text("protocols: 3\n")
    code, _, err = _main(["status", str(tmp_path / "junk")], capsys)
    assert code == 2 and "not a campaign description" in err
