"""Trial videos: rendered offscreen (EGL or OSMesa) in a child process, or a clear error."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from sawbench.campaign import plan_campaign
from sawbench.sim import video

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import toy_robots as toys  # noqa: E402

GLIDE = "toy_robots:GliderController"


@pytest.fixture
def rotation_campaign(tmp_path, monkeypatch):
    # The child process that renders must import the toy controller too.
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    (tmp_path / "r.yaml").write_text("test: rotation\nomega_rad_s: 1.0\ndurations_s: [1]\ntrials: 1\n"
                                     "settle_s: 0.5\nsettle_after_s: 0.5\n")
    c = plan_campaign([tmp_path / "r.yaml"], ["glide"], tmp_path / "camp")
    return c, str(toys.write_glider(tmp_path / "glider"))


def _render(campaign, profile, out, **kw):
    try:
        return video.render_trial_video(campaign.path, campaign.schedule[0].trial_id, out, robot=profile,
                                        controller=GLIDE, **kw)
    except video.RenderingUnavailable as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")


def test_gif_of_a_rotation_shows_the_robot_turning(rotation_campaign, tmp_path):
    from PIL import Image, ImageSequence
    campaign, profile = rotation_campaign
    info = _render(campaign, profile, tmp_path / "turn.gif", fps=10, width=160, height=120)
    assert info["status"] == "done" and info["backend"] in video.OFFSCREEN_BACKENDS
    # 0.5 s standing + 1 s turning + 0.5 s standing at 10 frames/s.
    assert info["frames"] == pytest.approx(20, abs=1)
    gif = Image.open(info["path"])
    frames, total_ms = [], 0
    for f in ImageSequence.Iterator(gif):
        frames.append(np.asarray(f.convert("RGB"), dtype=float))
        total_ms += f.info["duration"]
    # Pillow merges identical frames (standing still) into one longer frame.
    assert total_ms == pytest.approx(info["frames"] * 100, abs=20)
    assert frames[0].shape == (120, 160, 3)
    assert frames[0].std() > 1.0                          # not a blank image
    changed = np.abs(frames[-1] - frames[0]).max(axis=2) > 10
    assert changed.sum() > 30                             # the feet swung round in between


def test_mp4_default_path(rotation_campaign):
    imageio = pytest.importorskip("imageio.v2")
    pytest.importorskip("imageio_ffmpeg")
    campaign, profile = rotation_campaign
    info = _render(campaign, profile, None, fps=10, width=160, height=128)
    path = Path(info["path"])
    assert path == video.default_video_path(campaign.path, campaign.schedule[0].trial_id)
    reader = imageio.get_reader(str(path))
    n = sum(1 for _ in reader)
    reader.close()
    assert n == info["frames"]


def test_no_backend_says_what_to_install(rotation_campaign, tmp_path, monkeypatch):
    campaign, profile = rotation_campaign
    monkeypatch.setattr(video, "_active_backend", lambda: None)
    monkeypatch.setattr(video, "OFFSCREEN_BACKENDS", ("no-such-gl",))
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with pytest.raises(video.RenderingUnavailable, match="EGL .* OSMesa"):
        video.render_trial_video(campaign.path, campaign.schedule[0].trial_id, tmp_path / "x.gif",
                                 robot=profile, controller=GLIDE)


def test_unknown_trial_is_not_a_rendering_problem(rotation_campaign, tmp_path):
    campaign, profile = rotation_campaign
    try:
        video.render_trial_video(campaign.path, "rotation-glide-nope-r1", tmp_path / "x.gif",
                                 robot=profile, controller=GLIDE)
    except video.RenderingUnavailable as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")
    except video.SimulationError as exc:
        assert "unknown trial" in str(exc)
    else:
        pytest.fail("an unknown trial id was accepted")
