"""The reward curve PNG and the reward log reader."""
from __future__ import annotations

import pytest

from sawbench.train.curve import plot_reward_curve, read_reward_log

LOG = """step,episodes,episode_reward_mean,episode_length_mean,reward_mean
512,3,10.5,40,0.25
1024,3,,,0.3
1536,9,22.25,61.5,0.36
"""


def test_the_log_reads_numbers_and_empty_cells(tmp_path):
    (tmp_path / "reward_log.csv").write_text(LOG)
    rows = read_reward_log(tmp_path / "reward_log.csv")
    assert [r["step"] for r in rows] == [512, 1024, 1536]
    assert rows[1]["episode_reward_mean"] is None and rows[2]["episode_length_mean"] == pytest.approx(61.5)


def _spy_plots(monkeypatch) -> list:
    from matplotlib.axes import Axes

    drawn = []
    original = Axes.plot

    def spy(self, x, y, *args, **kwargs):
        drawn.append((list(x), list(y)))
        return original(self, x, y, *args, **kwargs)

    monkeypatch.setattr(Axes, "plot", spy)
    return drawn


def test_the_curve_plots_the_rollouts_with_finished_episodes(tmp_path, monkeypatch):
    (tmp_path / "reward_log.csv").write_text(LOG)
    drawn = _spy_plots(monkeypatch)
    out = plot_reward_curve(tmp_path / "reward_log.csv", tmp_path / "curve.png", "test")
    assert out.read_bytes()[:4] == b"\x89PNG"
    # the rollout without a finished episode (step 1024) is left out of both panels
    assert drawn == [([512.0, 1536.0], [10.5, 22.25]), ([512.0, 1536.0], [40.0, 61.5])]


def test_a_long_run_gets_a_moving_mean_over_ten_rollouts(tmp_path, monkeypatch):
    rows = ["step,episodes,episode_reward_mean,episode_length_mean,reward_mean"]
    rows += [f"{100 * (i + 1)},{i + 1},{i % 2 * 10},{i},1" for i in range(25)]   # reward 0, 10, 0, 10, ...
    (tmp_path / "reward_log.csv").write_text("\n".join(rows) + "\n")
    drawn = _spy_plots(monkeypatch)
    plot_reward_curve(tmp_path / "reward_log.csv", tmp_path / "curve.png", "test")
    raw, smooth = drawn[0][1], drawn[1][1]
    assert raw[:4] == [0, 10, 0, 10]
    # by hand: mean of 0 -> 0; of 0, 10 -> 5; of 0, 10, 0 -> 10/3; ten alternating values -> 5
    assert smooth[:3] == pytest.approx([0, 5, 10 / 3]) and smooth[9:] == pytest.approx([5.0] * 16)
    assert drawn[3][1][9] == pytest.approx(sum(range(10)) / 10)   # lengths 0..9
