"""The README's commands are run, so they never rot."""
from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from paths import REPO

README = (REPO / "README.md").read_text()
SAWBENCH = [sys.executable, "-m", "sawbench.cli.main"]


def _blocks(title: str) -> list[str]:
    section = README.split(f"## {title}", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```sh\n(.*?)```", section, re.S)


def _commands(title: str) -> list[str]:
    lines = []
    for block in _blocks(title):
        lines += [ln.strip() for ln in block.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    return lines


def _run(cmd: list[str], cwd: Path, stdin: str | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "160", "MPLBACKEND": "Agg"}
    proc = subprocess.run(cmd, cwd=cwd, input=stdin, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


def test_the_two_commands_are_near_the_top():
    head = README[:1500]
    assert "bash scripts/setup.sh && .venv/bin/sawbench demo --out demo" in head
    assert "bash scripts/setup.sh --test && .venv/bin/python -m pytest -q -n auto" in head
    ci = (REPO / ".ci" / "run").read_text()
    assert "bash scripts/setup.sh --test && .venv/bin/python -m pytest -q -n auto" in ci


@pytest.mark.slow
def test_quick_start_commands_run(tmp_path):
    """The Quick start as pasted into a shell: its block run by bash, in a folder like a clone's
    (``protocols/`` and the set-up ``.venv``), with no ``sawbench`` on the path before it."""
    (tmp_path / "protocols").symlink_to(REPO / "protocols")
    (tmp_path / ".venv").symlink_to(Path(sys.prefix))
    (block,) = _blocks("Quick start")
    commands = _commands("Quick start")
    assert commands[0] == "source .venv/bin/activate"
    assert len(commands) >= 11 and all(shlex.split(c, comments=True)[0] == "sawbench" for c in commands[1:])
    assert sum(1 for c in commands if shlex.split(c, comments=True)[1:2] == ["record"] and
               len(shlex.split(c, comments=True)) == 3) == 1  # the walk: the only command that reads stdin
    path = os.pathsep.join(p for p in os.environ.get("PATH", "").split(os.pathsep)
                           if not (Path(p) / "sawbench").exists())
    env = {**os.environ, "PATH": path, "COLUMNS": "160", "MPLBACKEND": "Agg"}
    env.pop("VIRTUAL_ENV", None)
    proc = subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, input="no\n\n\nq\n",
                          capture_output=True, text=True, env=env, timeout=1200)
    assert proc.returncode == 0, f"the Quick start failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
    summary = json.loads((tmp_path / "out/both/summary.json").read_text())
    sources = {r["source"] for r in summary["push"]} | {r["source"] for r in summary["velocity"]}
    assert sources == {"hardware", "sim"}
    # controller a on hardware and in simulation: the report puts them side by side
    assert any(r["controller"] == "a" for r in summary["sim_vs_hardware"])
    assert (tmp_path / "out/c/records.parquet").exists()


@pytest.mark.slow
def test_main_command_runs_the_demo(tmp_path):
    main = next(c for c in _commands("Two commands") if "sawbench demo" in c)
    argv = shlex.split(main.split("&&", 1)[1].strip())
    assert argv[0].endswith("sawbench")
    proc = _run(SAWBENCH + argv[1:], tmp_path)
    report = tmp_path / "demo" / "report" / "report.html"
    assert str(report.relative_to(tmp_path)) in proc.stdout
    assert re.search(r"\b\d+ trials? not run by the stop rule", proc.stdout), proc.stdout
    summary = json.loads((tmp_path / "demo/report/summary.json").read_text())
    for test in ("push", "rotation", "velocity", "energy"):
        assert summary[test], f"no {test} rows in the demo report"
        assert {r["controller"] for r in summary[test]} == {"base", "quick"}, test
    # the demo compares its two controllers on every test, and each wins something that holds after
    # Holm's adjustment: the trade-off the README promises
    verdict = [r for r in summary["verdict"] if r["kind"] == "controllers"]
    assert {r["metric"] for r in verdict} >= {"push_impulse_tolerance", "push_success", "rotation_abs_error_deg",
                                               "velocity_abs_error_m_s", "cost_of_transport"}
    winners = {r["better"] for r in verdict if r["claim"] == "finding"}
    assert winners == {"base (sim)", "quick (sim)"}, [r["statement"] for r in verdict if r["claim"] == "finding"]
    assert all(r["p_value_holm"] < 0.05 for r in verdict if r["claim"] == "finding")
