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


def test_the_command_line_bar_is_a_callback_or_nothing(capsys):
    with progress_bar(False) as off:
        assert off is None
    with progress_bar(True) as bar:
        bar(0, 3)
        bar(3, 3)
    assert "3/3" in capsys.readouterr().err
