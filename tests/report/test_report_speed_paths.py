"""The report's faster paths give what the plain paths give.

- text drawn from the rasterised-string cache looks like matplotlib's own text (same ink,
  within half a pixel), is the same bytes whether the cache is cold or warm, and math text
  is left to matplotlib;
- PNG files hold exactly the drawn pixels (RGB when opaque, RGBA when not);
- the metric tables and the comparison tables together are ``compute_metrics``;
- each test's rows are prepared once, before the forks: no forked process prepares them;
- campaign headers and campaign labels are what they were;
- table rows sorted by ranks per column are in the order of sorting by every cell's key;
- the warnings are those of a row-by-row check, and the collector paused for a report is
  running again after it, also when the report fails.
"""
from __future__ import annotations

import gc
import os
import pickle
import random
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image

from sawbench.report import build
from sawbench.report.verdict.compare import sim_vs_hardware
from sawbench.report.metrics import checks
from sawbench.report.render import figures
from sawbench.report.render.push_grids import PushGrids
from sawbench.report.metrics import frame
from sawbench.report.render import html
from sawbench.report.render import text_cache
from sawbench.report.build import campaign_headers, comparison_tables, compute_metrics, label_campaigns, metric_tables

needs_fork = pytest.mark.skipif(not hasattr(os, "fork") or (os.cpu_count() or 1) < 2,
                                reason="runs in this process without fork or with one CPU")
needs_cache = pytest.mark.skipif(not text_cache.ENABLED, reason="this matplotlib draws all text itself")


def _text_figure(labels=("5/5\n+2 not run", "duration (ms)", "0.25", "impulse (N·s)"), rotate=(0, 0, 0, 90)):
    fig = plt.figure(figsize=(3.0, 2.0), dpi=100)
    for k, (s, angle) in enumerate(zip(labels, rotate)):
        fig.text(0.1 + 0.2 * k, 0.3 + 0.1 * k, s, fontsize=8, rotation=angle, color="black")
    return fig


def _pixels(fig, canvas_cls) -> np.ndarray:
    canvas = canvas_cls(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].astype(int).copy()


def _ink(img: np.ndarray) -> np.ndarray:
    return img.min(axis=2) < 128  # dark pixels: the glyphs' cores


@needs_cache
def test_cached_text_has_matplotlibs_ink_within_a_pixel():
    fig = _text_figure()
    stock, cached = _pixels(fig, FigureCanvasAgg), _pixels(fig, text_cache.TextCachingCanvas)
    plt.close(fig)
    a, b = _ink(stock), _ink(cached)
    assert a.sum() > 300  # there is text to compare
    # the same amount of ink (glyphs are rasterised by the same FreeType calls)...
    assert abs(int(a.sum()) - int(b.sum())) <= 0.15 * a.sum()
    # ...at the same place: every dark pixel of one has a dark pixel of the other within one pixel
    grown = np.zeros_like(b)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            grown |= np.roll(np.roll(b, dy, axis=0), dx, axis=1)
    assert (a & ~grown).sum() <= 0.02 * a.sum()
    ys, xs = np.nonzero(a)
    ys2, xs2 = np.nonzero(b)
    assert abs(ys.min() - ys2.min()) <= 1 and abs(xs.max() - xs2.max()) <= 1


@needs_cache
def test_cached_text_is_the_same_bytes_cold_and_warm():
    text_cache.clear()
    fig = _text_figure()
    cold = _pixels(fig, text_cache.TextCachingCanvas)
    warm = _pixels(fig, text_cache.TextCachingCanvas)
    text_cache.clear()
    again = _pixels(fig, text_cache.TextCachingCanvas)
    plt.close(fig)
    assert np.array_equal(cold, warm) and np.array_equal(cold, again)
    assert cold.min() < 100  # something was drawn


@needs_cache
def test_text_learned_elsewhere_is_merged_and_drawn_the_same(monkeypatch):
    """What one process rasterised and measured, merged into another's caches, draws the same bytes."""
    text_cache.clear()
    fig = _text_figure()
    before = text_cache.mark()
    first = _pixels(fig, text_cache.TextCachingCanvas)
    learned = text_cache.added_since(before)
    drawn = {k[0] for k, _ in learned["text"]}
    assert {"duration (ms)", "0.25", "impulse (N·s)"} <= drawn
    assert learned["metrics"] and all(len(v) == 3 for _, v in learned["metrics"])
    text_cache.clear()
    text_cache.merge(pickle.loads(pickle.dumps(learned)))  # as it crosses from a forked process

    def nothing_new(*args, **kwargs):
        raise AssertionError("a merged string was rasterised or measured again")

    monkeypatch.setattr(text_cache, "_rasterise", nothing_new)
    monkeypatch.setattr(text_cache.RendererAgg, "get_text_width_height_descent", nothing_new)
    again = _pixels(fig, text_cache.TextCachingCanvas)
    plt.close(fig)
    assert np.array_equal(first, again)


_CHILD_TEXT_CHECK = """
import os, sys, time
from pathlib import Path
from matplotlib.figure import Figure
from sawbench.report.render import figure_jobs, text_cache

def labelled(label):
    fig = Figure(figsize=(2.0, 1.0), dpi=100)
    fig.text(0.1, 0.5, label, fontsize=9)
    return fig, {"pid": os.getpid()}

labels = [f"label drawn by job {k}" for k in range(6)]
jobs = [figure_jobs.FigureJob("push", f"job-{k}", (lambda s=s: labelled(s)), None, cost=2.0)
        for k, s in enumerate(labels)]
drawing = figure_jobs.Drawing(jobs, Path(sys.argv[1]), ("png",), parallel=True)
deadline = time.monotonic() + 60.0
while drawing._counter._value.value < len(drawing.queue) and time.monotonic() < deadline:
    time.sleep(0.01)  # until the forked process has taken every job
drawn = drawing.finish()
by_child = [s for s, d in zip(labels, drawn) if d.info["pid"] != os.getpid()]
assert by_child, "no figure was drawn by a forked process"
assert set(by_child) <= {k[0] for k in text_cache._CACHE}, "the children's text is not kept here"
assert set(by_child) <= {k[0] for k in text_cache._METRICS}, "the children's text metrics are not kept here"
print("kept", len(by_child))
"""


@needs_cache
@needs_fork
def test_text_the_drawing_processes_rasterised_is_kept_here(tmp_path):
    # in a process of its own: a thread that is not a daemon (one a browser or device test left
    # running) keeps a report from forking
    done = subprocess.run([sys.executable, "-c", _CHILD_TEXT_CHECK, str(tmp_path / "figures")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("kept ")


def test_math_text_is_drawn_by_matplotlib():
    fig = _text_figure(labels=("$x^2$", r"$\alpha$"), rotate=(0, 0))
    assert np.array_equal(_pixels(fig, FigureCanvasAgg), _pixels(fig, text_cache.TextCachingCanvas))
    plt.close(fig)


@pytest.mark.parametrize("transparent", [False, True])
def test_png_holds_the_drawn_pixels(tmp_path, transparent):
    fig, ax = plt.subplots(figsize=(2.0, 1.5))
    ax.plot([0, 1], [0, 1], color="#0072B2")
    ax.set_title("velocity (m/s)")
    if transparent:
        fig.patch.set_alpha(0.0)
        ax.patch.set_alpha(0.0)
    figures.write_png(fig, tmp_path / "f.png", dpi=90)
    canvas = text_cache.TextCachingCanvas(fig)
    fig.dpi = 90
    canvas.draw()
    drawn = np.asarray(canvas.buffer_rgba())
    plt.close(fig)
    with Image.open(tmp_path / "f.png") as im:
        assert im.mode == ("RGBA" if transparent else "RGB")
        assert im.size == (drawn.shape[1], drawn.shape[0]) == (180, 135)
        assert round(im.info["dpi"][0]) == 90
        got = np.asarray(im)
    assert np.array_equal(got, drawn if transparent else drawn[..., :3])


def test_metric_and_comparison_tables_are_compute_metrics(golden):
    whole = compute_metrics(golden)
    parts = {**metric_tables(golden), **comparison_tables(golden),
             "sim_vs_hardware": sim_vs_hardware(build.compute_verdict(golden))}
    assert list(parts) == list(whole)
    for name, table in whole.items():
        pd.testing.assert_frame_equal(parts[name], table, obj=name)
    with pytest.raises(ValueError, match="unknown continuous test"):
        compute_metrics(golden, "ttest")


@needs_fork
def test_no_forked_process_prepares_the_records_again(golden, tmp_path, monkeypatch):
    log = tmp_path / "prepared.txt"
    real = frame._prepare

    def logged(records, test):
        with open(log, "a", encoding="utf-8") as f:  # appended by whichever process prepares
            f.write(f"{os.getpid()} {test}\n")
        return real(records, test)

    monkeypatch.setattr(frame, "_prepare", logged)
    build.build_report_from_records(golden, tmp_path / "rep", parallel=True)
    lines = [line.split() for line in log.read_text(encoding="utf-8").splitlines()]
    assert lines
    assert {pid for pid, _ in lines} == {str(os.getpid())}
    tests = [t for _, t in lines if t != "None"]
    assert sorted(tests) == sorted(set(tests))  # and each test once
    assert set(tests) >= {"push", "rotation", "velocity"}


def test_labels_are_kept_without_a_copy_when_nothing_is_repeated(golden):
    assert label_campaigns(golden) is golden
    twice = pd.concat([golden, golden.assign(campaign_id="later")], ignore_index=True)
    labelled = label_campaigns(twice)
    assert labelled is not twice and twice["controller"].isin(["a", "b"]).all()  # the input is left alone
    assert set(labelled["controller"]) == {"a [" + str(golden["campaign_id"].iloc[0]) + "]", "a [later]",
                                           "b [" + str(golden["campaign_id"].iloc[0]) + "]", "b [later]"}


def test_headers_give_the_first_and_last_record_times(golden):
    times = pd.Series(["2025-03-01T10:00:00+00:00", "2025-03-02T09:30:00+01:00", "2025-02-28T23:00:00-02:00"])
    df = golden.assign(recorded_at=[times[i % 3] for i in range(len(golden))])
    df.loc[df.index[:2], "recorded_at"] = None
    (head,) = campaign_headers(df)
    # by hand, in UTC: 2025-03-01 10:00, 2025-03-02 08:30, 2025-03-01 01:00
    assert head["first_recorded_at"] == "2025-03-01T01:00:00+00:00"
    assert head["last_recorded_at"] == "2025-03-02T08:30:00+00:00"
    (none,) = campaign_headers(golden.assign(recorded_at=None))
    assert none["first_recorded_at"] is None and none["last_recorded_at"] is None


def test_push_grid_in_layers_is_the_full_drawing_but_for_the_frames(golden, tmp_path):
    push = compute_metrics(golden)["push"]
    colours = figures.controller_colours(golden["controller"].unique())
    grids = PushGrids(push, colours)
    series = figures._series(push)
    for ctrl, src in series:  # the second grid comes from the saved shared layer
        fig = grids.figure(ctrl, src)
        figures.write_png(fig, tmp_path / f"{ctrl}.png", dpi=80)
        with Image.open(tmp_path / f"{ctrl}.png") as im:
            layered = np.asarray(im).astype(int)
        fig.dpi = 80
        canvas = text_cache.TextCachingCanvas(fig)
        canvas.draw()  # one plain drawing of everything
        full = np.asarray(canvas.buffer_rgba())[..., :3].astype(int)
        differs = np.abs(layered - full).max(axis=2) > 0
        # allowed: the axes frames, drawn a second time over the cells (within 2 px of each frame)
        frames = np.zeros_like(differs)
        height = differs.shape[0]
        for ax in fig.axes:
            x0, y0, x1, y1 = ax.get_window_extent().extents
            top, bottom = int(height - y1), int(height - y0)
            for cols, rows in ((slice(int(x0) - 2, int(x0) + 3), slice(top - 2, bottom + 3)),
                               (slice(int(x1) - 2, int(x1) + 3), slice(top - 2, bottom + 3)),
                               (slice(int(x0) - 2, int(x1) + 3), slice(top - 2, top + 3)),
                               (slice(int(x0) - 2, int(x1) + 3), slice(bottom - 2, bottom + 3))):
                frames[rows, cols] = True
        assert not (differs & ~frames).any(), (ctrl, src)
        assert layered.min() < 60  # labels and cells were drawn
    plt.close(grids.fig)


def test_rows_sorted_by_ranks_are_in_the_order_of_every_cells_key():
    rng = random.Random(7)
    # ties, numbers in text, numbers as numbers, True beside 1, missing values of three kinds
    values = ["79 N", "214 N", "+x", "-x", None, np.nan, pd.NA, 1, 1.0, True, 2.5, "a10", "a9", "", "b"]
    for _ in range(200):
        n = rng.randint(2, 40)
        t = pd.DataFrame({"a": [rng.choice(values) for _ in range(n)], "b": [rng.choice(values) for _ in range(n)],
                          "row": range(n)})
        keys = [(html.natural_key(a), html.natural_key(b)) for a, b in zip(t["a"], t["b"])]
        expected = sorted(range(n), key=keys.__getitem__)  # stable, as sort_rows promises
        assert html.sort_rows(t, ["a", "b"])["row"].tolist() == expected


def test_warnings_are_those_of_a_row_by_row_check(golden):
    df = golden.copy()
    run = df.index[df["status"] == "done"]
    push = [i for i in run if df.at[i, "test"] == "push"][:2]
    rot = [i for i in run if df.at[i, "test"] == "rotation"][:1]
    df["measured_force_n"] = df["force_n"].astype(float)
    df.loc[push[0], "measured_force_n"] = df.at[push[0], "force_n"] * 1.5  # 50 % off the nominal
    df.loc[push[1], "fell"] = None
    df.loc[rot[0], "drift_m"] = -0.1
    got = checks.report_warnings(df)
    suspicious = got[got["category"] == "suspicious value"]["message"].tolist()
    ids = [df.at[i, "trial_id"] for i in (push[0], push[1], rot[0])]
    # by hand: one warning per altered trial, in the order of the checks
    assert [m.split(":")[0] for m in suspicious] == [f"trial {ids[1]}", f"trial {ids[0]}", f"trial {ids[2]}"]
    assert "differs from nominal" in suspicious[1] and "negative drift -0.1 m" in suspicious[2]


def test_a_report_leaves_the_collector_running(golden, tmp_path, monkeypatch):
    seen = []
    real = build.comparison_tables
    monkeypatch.setattr(build, "comparison_tables", lambda *a, **k: (seen.append(gc.isenabled()), real(*a, **k))[1])
    assert gc.isenabled()
    build.build_report_from_records(golden, tmp_path / "rep", parallel=False)
    assert seen == [False] and gc.isenabled()

    def fail(*a, **k):
        raise RuntimeError("boom")

    monkeypatch.setattr(build, "comparison_tables", fail)
    with pytest.raises(RuntimeError, match="boom"):
        build.build_report_from_records(golden, tmp_path / "rep2", parallel=False)
    assert gc.isenabled()
    gc.disable()  # a caller that keeps it off finds it off
    try:
        monkeypatch.setattr(build, "comparison_tables", real)
        build.build_report_from_records(golden, tmp_path / "rep3", parallel=False)
        assert not gc.isenabled()
    finally:
        gc.enable()
