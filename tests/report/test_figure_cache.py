"""The figure cache, the reused push-grid figure and the once-per-report preparation of records."""
from datetime import datetime, timezone

import matplotlib.pyplot as plt
import pandas as pd
import pytest

from sawbench.report import build_report_from_records, compute_metrics
from sawbench.report.render import figures
from sawbench.report.render.push_grids import PushGrids, push_grid_figure
from sawbench.report.metrics import frame
from sawbench.report.render.figure_jobs import MANIFEST, FigureJob, figure_key
from sawbench.report.render.tradeoff import panel_data

WHEN = datetime(2025, 4, 1, tzinfo=timezone.utc)


@pytest.fixture
def saved(monkeypatch):
    """Names of the figures written to disk (drawn, not taken from the cache), in this process."""
    names = []
    original = figures.save_figure

    def counting(fig, directory, name, *args, **kwargs):
        names.append(name)
        return original(fig, directory, name, *args, **kwargs)

    monkeypatch.setattr(figures, "save_figure", counting)
    return names


def _build(records, out):
    return build_report_from_records(records, out, generated_at=WHEN, parallel=False)


def test_a_second_report_with_the_same_records_redraws_nothing(golden, tmp_path, saved):
    first = _build(golden, tmp_path / "rep")
    drawn_first = list(saved)
    assert "push-grid-a-hardware" in drawn_first and "tradeoff-push_success" in drawn_first
    html_first = first.html.read_bytes()
    pngs = {p.name: p.read_bytes() for p in (tmp_path / "rep" / "figures").glob("*.png")}
    saved.clear()
    second = _build(golden, tmp_path / "rep")
    assert saved == []                                            # nothing drawn
    assert second.html.read_bytes() == html_first                 # the same report, images included
    assert {p.name for p in second.figures} == {p.name for p in first.figures}
    assert {p.name: p.read_bytes() for p in (tmp_path / "rep" / "figures").glob("*.png")} == pngs


def test_a_changed_push_record_redraws_only_the_figures_that_show_it(golden, tmp_path, saved):
    _build(golden, tmp_path / "rep")
    changed = golden.copy()
    # one run push trial of controller b, +x 100 N 200 ms: survived -> fell
    pick = changed.index[(changed["test"] == "push") & (changed["controller"] == "b") & (changed["status"] == "done")
                         & (changed["force_n"] == 100) & (changed["fell"].astype(str).str.lower() == "false")][0]
    changed.loc[pick, "fell"] = True
    saved.clear()
    rebuilt = _build(changed, tmp_path / "rep")
    # b's grid, success against impulse and the push-success panel; b's +x tolerance has too few
    # impulses for a fit either way, so the points of the tolerance panel are the same and it
    # stays, as do a's grid, the rotation and walk figures and their panels
    points = [panel_data(compute_metrics(r)) for r in (golden, changed)]
    tol = [p[p["metric"] == "push_impulse_tolerance"].reset_index(drop=True) for p in points]
    pd.testing.assert_frame_equal(tol[0], tol[1])
    assert set(saved) == {"push-grid-b-hardware", "push-success-impulse", "tradeoff-push_success"}
    # and the result is what a report from scratch gives
    fresh = _build(changed, tmp_path / "fresh")
    assert rebuilt.html.read_bytes() == fresh.html.read_bytes()


def test_a_damaged_cache_or_a_deleted_figure_means_drawing_again(golden, tmp_path, saved):
    _build(golden, tmp_path / "rep")
    (tmp_path / "rep" / "figures" / MANIFEST).write_text("{not json", encoding="utf-8")
    saved.clear()
    _build(golden, tmp_path / "rep")
    assert "walk" in saved and "push-grid-a-hardware" in saved
    (tmp_path / "rep" / "figures" / "walk.png").unlink()
    saved.clear()
    _build(golden, tmp_path / "rep")
    assert saved == ["walk"]


def test_asking_for_svg_is_a_different_key():
    job = FigureJob("walk", "walk", lambda: (None, {}), (pd.DataFrame({"x": [1.0]}),))
    assert figure_key(job, ("png",)) != figure_key(job, ("png", "svg"))
    same = FigureJob("walk", "walk", lambda: (None, {}), (pd.DataFrame({"x": [1.0]}),))
    other = FigureJob("walk", "walk", lambda: (None, {}), (pd.DataFrame({"x": [1.5]}),))
    assert figure_key(job, ("png",)) == figure_key(same, ("png",)) != figure_key(other, ("png",))
    assert figure_key(FigureJob("power", "power", lambda: (None, {}), None), ("png",)) is None


def test_the_reused_push_grid_is_the_same_image_as_a_fresh_one(golden, tmp_path):
    push = compute_metrics(golden)["push"]
    colours = figures.controller_colours(golden["controller"].unique())
    series = figures._series(push)
    assert len(series) >= 2
    grids = PushGrids(push, colours)
    for ctrl, src in reversed(series):            # b first: a's grid is drawn on b's figure
        reused = figures.save_figure(grids.figure(ctrl, src), tmp_path / "reused", f"{ctrl}-{src}", close=False)
        fresh = figures.save_figure(push_grid_figure(push, ctrl, src, colours), tmp_path / "fresh",
                                    f"{ctrl}-{src}")
        assert reused["png"].read_bytes() == fresh["png"].read_bytes()
        labels = [t.get_text() for t in grids.fig.axes[0].texts if t.get_gid() == "cell-label"]
        assert len(labels) == len(set(zip(push["force_n"], push["duration_ms"])) & set(
            zip(push.loc[push["direction"] == "+x", "force_n"], push.loc[push["direction"] == "+x", "duration_ms"])))
    plt.close(grids.fig)


def test_prepare_inside_shared_is_computed_once_and_copied(golden, monkeypatch):
    calls = []
    original = frame._prepare
    monkeypatch.setattr(frame, "_prepare", lambda records, test: calls.append(test) or original(records, test))
    outside = frame.prepare(golden, "push")
    with frame.shared(golden):
        first = frame.prepare(golden, "push")
        first.loc[first.index[0], "status"] = "invalid"           # a caller changing its copy ...
        second = frame.prepare(golden, "push")
        frame.prepare(golden.copy(), "push")                       # another frame is not shared
    assert calls == ["push", "push", "push"]
    pd.testing.assert_frame_equal(second, outside)                # ... changes nothing for the next
    assert first["status"].iloc[0] == "invalid" != second["status"].iloc[0]
