"""The run's progress is a callback: the library reports, the command line draws."""
from __future__ import annotations

import sys
from pathlib import Path

from sawbench.campaign import plan_campaign
from sawbench.cli.simulate import progress_bar
from sawbench.sim import runner

sys.path.insert(0, str(Path(__file__).resolve().parent))  # toy_robots, also for worker processes
import toy_robots as toys  # noqa: E402

# 2 directions x 2 forces x 2 repeats = 8 trials; the passive post falls under 200 N, so
# first_failure skips the second repeat of those conditions
PUSH = """\
test: push
directions: ["+x", "-y"]
forces: [{force_n: 5}, {force_n: 200}]
durations_ms: [300]
trials_per_condition: 2
stop_rule: first_failure
settle_s: 0.3
recovery_window_s: 1
"""


def test_progress_is_called_once_at_start_and_once_per_finished_or_skipped_trial(tmp_path):
    proto = tmp_path / "push.yaml"
    proto.write_text(PUSH)
    camp = plan_campaign([proto], ["zero"], tmp_path / "camp", seed=3)
    calls: list[tuple[int, int]] = []
    s = runner.simulate_campaign(camp.path, robot=str(toys.write_post(tmp_path / "post")),
                                 controller="toy_robots:ZeroController", progress=lambda f, t: calls.append((f, t)))
    assert s.trials_planned == 8 and s.trials_run + s.not_run == 8
    assert s.not_run == 2 and s.fell == 2          # the two 200 N first repeats fell, their second ones skipped
    assert calls == [(i, 8) for i in range(9)]
    # a resumed run has nothing left: one call, with nothing to do
    again: list[tuple[int, int]] = []
    runner.simulate_campaign(camp.path, robot=str(toys.write_post(tmp_path / "post2")),
                             controller="toy_robots:ZeroController", progress=lambda f, t: again.append((f, t)))
    assert again == [(0, 0)]


def test_the_command_line_progress_is_a_callback_or_nothing(capsys):
    with progress_bar(False) as off:
        assert off is None
    with progress_bar(True) as bar:      # under pytest neither stream is a terminal: lines on stdout
        bar(0, 3)
        bar(3, 3)
    out = capsys.readouterr()
    assert out.out.splitlines() == ["simulating: 0/3 trials (0 %), 0 s elapsed", "simulating: 3/3 trials (100 %), 0 s elapsed"]
    assert out.err == ""


def test_progress_lines_in_a_log_every_5_percent_at_most_every_10_seconds():
    from io import StringIO

    from sawbench.cli.simulate import ProgressLines

    now = [0.0]
    log = StringIO()
    lines = ProgressLines(log, clock=lambda: now[0])
    for finished in range(0, 101):
        now[0] = finished * 3.0            # a trial every 3 s
        lines(finished, 100)
    text = log.getvalue().splitlines()
    # the start; then every 5 % when 10 s have passed (trials 5, 10, ..., all 15 s apart); the end once
    assert text[0] == "simulating: 0/100 trials (0 %), 0 s elapsed"
    assert text[1] == "simulating: 5/100 trials (5 %), 15 s elapsed, about 4 min 45 s left"
    assert text[-1] == "simulating: 100/100 trials (100 %), 5 min 00 s elapsed"
    assert len(text) == 21
    quick = StringIO()
    lines = ProgressLines(quick, clock=lambda: 1.0)   # all at once: only the start and the end
    for finished in range(0, 11):
        lines(finished, 10)
    assert len(quick.getvalue().splitlines()) == 2


def test_simulate_help_is_readable_at_80_columns():
    from typer.testing import CliRunner

    from sawbench.cli.main import app

    result = CliRunner().invoke(app, ["simulate", "--help"], env={"COLUMNS": "80", "TERM": "dumb"})
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert "<bool>" not in result.output and "…" not in result.output
    text = " ".join(result.output.split())
    for option in ("--batch", "--workers", "--traces", "--no-progress", "--check", "--help"):
        assert option in text
    assert "traces/TRIAL_ID.parquet" in text and "sawbench simulate protocols/velocity.yaml" in text
