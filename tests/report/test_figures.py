"""Figures, checked on the data handed to matplotlib (not on pixels)."""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from sawbench.report import compute_metrics
from sawbench.report.render.figures import (
    A4_PRINT_WIDTH_IN,
    OKABE_ITO,
    SUCCESS_CMAP,
    controller_colours,
    rotation_figure,
    series_labels,
    success_impulse_figure,
    walk_figure,
)
from sawbench.report.render.html import column_label, natural_key, sort_rows
from sawbench.report.render.push_grids import push_grid_figure


@pytest.fixture
def metrics(golden):
    return compute_metrics(golden)


@pytest.fixture
def colours(golden):
    return controller_colours(golden["controller"].unique())


def test_colours_are_stable_and_colour_blind_safe():
    assert controller_colours(["b", "a"]) == {"a": OKABE_ITO[0], "b": OKABE_ITO[1]}


def test_push_grid_cells_annotated_and_untested_cells_distinct(metrics, colours):
    fig = push_grid_figure(metrics["push"], "a", "hardware", colours)
    ax_px, ax_mx = fig.axes[0], fig.axes[1]
    assert ax_px.get_title() == "push +x" and ax_mx.get_title() == "push -x"
    grid = ax_px.images[0].get_array()
    # rows: forces 100, 150 (bottom to top); columns: durations 200, 400
    assert grid[0, 0] == pytest.approx(1.0) and grid[1, 0] == pytest.approx(2 / 3)
    assert grid[0, 1] == pytest.approx(0.5) and grid[1, 1] == pytest.approx(0.0)
    labels = {(round(t.get_position()[0]), round(t.get_position()[1])): t.get_text()
              for t in ax_px.texts if t.get_gid() == "cell-label"}
    assert labels[(0, 0)] == "5/5"
    assert labels[(0, 1)] == "2/3\n+2 not run"
    assert labels[(1, 1)].startswith("0/1")  # a real 0 % cell keeps its colour and count
    assert ax_mx.images[0].get_array()[0, 0] == pytest.approx(1.0)
    assert fig._suptitle.get_color() == colours["a"]
    plt.close(fig)


def test_push_grid_untested_cells_are_not_zero(metrics, colours):
    # b ran only the 200 ms column of +x and nothing in -x; the grid axes are the union.
    fig = push_grid_figure(metrics["push"], "b", "hardware", colours)
    ax_px, ax_mx = fig.axes[0], fig.axes[1]
    px = ax_px.images[0].get_array()
    assert px.shape == (2, 2)
    assert list(np.ma.getmaskarray(px)[:, 1]) == [True, True]  # 400 ms column: no colour at all
    assert px[0, 0] == pytest.approx(0.8) and px[1, 0] == pytest.approx(1.0)
    for ax, n in ((ax_px, 2), (ax_mx, 1)):
        untested = [p for p in ax.patches if p.get_gid() == "untested"]
        # never planned for b: white and plain (hatching is kept for "not run")
        assert len(untested) == n and not any(p.get_hatch() for p in untested)
        assert all(p.get_facecolor()[:3] == (1.0, 1.0, 1.0) for p in untested)
        assert sum(t.get_text() == "not tested" for t in ax.texts) == n
    plt.close(fig)


def test_success_impulse_points_and_fit_curve(metrics, colours):
    fig = success_impulse_figure(metrics["push"], metrics["impulse_tolerance"], colours)
    ax = fig.axes[0]
    pts = next(c for c in ax.collections if c.get_gid() == "points:a:hardware")
    xy = sorted(map(tuple, pts.get_offsets()))
    assert xy == [(20, 1.0), (30, pytest.approx(2 / 3)), (40, 0.5), (60, 0.0)]
    fit = next(line for line in ax.lines if line.get_gid() == "fit:a:hardware")
    x, y = fit.get_data()
    assert x.min() == 20 and x.max() == 60  # drawn over the tested range only
    tol = metrics["impulse_tolerance"]
    row = tol[(tol.controller == "a") & (tol.direction == "+x") & tol.duration_ms.isna()].iloc[0]
    assert y[0] == pytest.approx(1 / (1 + np.exp(-(row.intercept + row.slope_per_ns * 20))))
    plt.close(fig)


def test_rotation_bars_and_error_bars(metrics, colours):
    fig = rotation_figure(metrics["rotation"], colours)
    ax_drift, ax_err = fig.axes[0], fig.axes[1]
    cont = {c.get_label(): c for c in ax_err.containers if hasattr(c, "patches")}
    bars = cont["a (hardware)"]
    assert [p.get_height() for p in bars.patches] == pytest.approx([3.0, 10.0])
    assert bars.patches[0].get_facecolor()[:3] == pytest.approx(plt.matplotlib.colors.to_rgb(colours["a"]))
    # std error bars: 1 deg at 1 s; none at 5 s (one trial: the std is undefined), marked n = 1
    lines = [c for c in ax_err.collections if c.get_gid() == "std:a:hardware"]
    segs = [seg for coll in lines for seg in coll.get_segments()]
    assert len(segs) == 1
    (x0, y0), (x1, y1) = segs[0]
    assert x0 == pytest.approx(bars.patches[0].get_x() + bars.patches[0].get_width() / 2)
    assert (y0, y1) == (pytest.approx(2.0), pytest.approx(4.0))
    marks = [t for t in ax_err.texts if t.get_gid() == "n=1"]
    assert [m.get_text() for m in marks] == ["n = 1"]
    assert marks[0].xy[0] == pytest.approx(bars.patches[1].get_x() + bars.patches[1].get_width() / 2)
    drift = {c.get_label(): c for c in ax_drift.containers if hasattr(c, "patches")}
    assert [p.get_height() for p in drift["b (hardware)"].patches] == pytest.approx([0.02])
    plt.close(fig)


def test_walk_figure_distance_velocity_energy(metrics, colours):
    fig = walk_figure(metrics["velocity"], metrics["energy"], colours)
    ax_d, ax_v, ax_e = fig.axes[:3]
    vel = {c.get_label(): c for c in ax_v.containers if hasattr(c, "patches")}
    assert vel["a (hardware)"].patches[0].get_height() == pytest.approx(1.13)
    assert vel["a (sim)"].patches[0].get_height() == pytest.approx(0.97)
    assert vel["a (sim)"].patches[0].get_hatch()  # simulation is hatched, same colour
    commanded = next(c for c in ax_d.collections if c.get_gid() == "commanded")
    assert commanded.get_segments()[0][0][1] == pytest.approx(10.0)
    en = {c.get_label(): c for c in ax_e.containers if hasattr(c, "patches")}
    assert en["a (hardware)"].patches[0].get_height() == pytest.approx((1500 / 11.2 + 1600 / 11.4) / 2)
    plt.close(fig)


def _push_row(force, trials, successes, not_run=0, pending=0, controller="a", direction="+x", duration=200.0):
    return {"controller": controller, "source": "hardware", "direction": direction, "force_n": force,
            "duration_ms": duration, "impulse_ns": force * duration / 1000, "trials": trials,
            "successes": successes, "success_rate": successes / trials if trials else np.nan,
            "ci_low": np.nan, "ci_high": np.nan, "planned": trials + not_run + pending, "not_run": not_run,
            "pending": pending, "excluded": 0}


def test_success_scale_has_no_grey_and_unrun_cells_are_told_apart():
    # chroma (max - min of r, g, b) over the whole scale: a grey has none
    rgb = plt.get_cmap(SUCCESS_CMAP)(np.linspace(0, 1, 256))[:, :3]
    assert (rgb.max(axis=1) - rgb.min(axis=1)).min() > 0.2
    push = pd.DataFrame([_push_row(50, 4, 2), _push_row(100, 0, 0, not_run=5), _push_row(150, 0, 0, pending=5),
                         _push_row(200, 2, 1, pending=3)])
    fig = push_grid_figure(push, "a", "hardware", {"a": OKABE_ITO[0]})
    ax = fig.axes[0]
    kinds = {p.get_gid(): p for p in ax.patches}
    assert set(kinds) == {"not_run", "pending"}
    assert kinds["not_run"].get_hatch() and not kinds["pending"].get_hatch()  # hatching alone means not run
    labels = [t.get_text() for t in ax.texts if t.get_gid() == "cell-label"]
    assert labels == ["2/4", "0 run\n5 not run", "5 pending", "1/2\n+3 pending"]
    grid = ax.images[0].get_array()
    assert grid[0, 0] == pytest.approx(0.5) and grid[3, 0] == pytest.approx(0.5)
    assert list(np.ma.getmaskarray(grid)[:, 0]) == [False, True, True, False]
    plt.close(fig)


def test_push_grid_labels_print_at_7_pt_on_a4(metrics, colours):
    fig = push_grid_figure(metrics["push"], "a", "hardware", colours)
    width = fig.get_size_inches()[0]
    # the report prints a figure at its own width when it fits the page, else scaled to the page
    scale = min(1.0, A4_PRINT_WIDTH_IN / width)
    sizes = [t.get_fontsize() for t in fig.axes[0].texts if t.get_gid() == "cell-label"]
    assert sizes and min(sizes) * scale >= 7.0
    assert A4_PRINT_WIDTH_IN == pytest.approx((210 - 24) / 25.4)
    plt.close(fig)


def test_legends_sit_beside_the_axes(golden):
    # one long controller name: its legend label must still fit inside the figure
    golden = golden.replace({"controller": {"b": "single_contact_with_push_recovery_steps"}})
    metrics = compute_metrics(golden)
    colours = controller_colours(golden["controller"].unique())
    labels = series_labels(golden)
    for fig in (rotation_figure(metrics["rotation"], colours, labels),
                walk_figure(metrics["velocity"], metrics["energy"], colours, labels),
                success_impulse_figure(metrics["push"], metrics["impulse_tolerance"], colours, labels)):
        fig.canvas.draw()
        legend = fig.legends[0].get_window_extent()
        right_of_axes = max(ax.get_window_extent().x1 for ax in fig.axes)
        assert legend.x0 >= right_of_axes
        assert legend.x1 <= fig.bbox.x1 + 1  # inside the figure
        plt.close(fig)


def test_no_empty_panels(metrics, colours):
    empty_vel = metrics["velocity"].iloc[0:0]
    fig = walk_figure(empty_vel, metrics["energy"], colours)
    assert [ax.get_title() for ax in fig.axes] == ["energy"]
    plt.close(fig)
    fig = walk_figure(metrics["velocity"], metrics["energy"].iloc[0:0], colours)
    assert [ax.get_title() for ax in fig.axes][:2] == ["distance walked (dotted: commanded)", "velocity"]
    assert len(fig.axes) == 2
    plt.close(fig)
    # only +x was run: the success-impulse figure has one panel, not one per planned direction
    push = metrics["push"].copy()
    push.loc[push["direction"] != "+x", "trials"] = 0
    fig = success_impulse_figure(push, metrics["impulse_tolerance"], colours)
    assert [ax.get_title() for ax in fig.axes] == ["push +x"]
    plt.close(fig)
    # a rotation panel with nothing to show says so
    rot = metrics["rotation"].copy()
    rot["drift_m_mean"] = np.nan
    fig = rotation_figure(rot, colours)
    assert [t.get_text() for t in fig.axes[0].texts if t.get_gid() == "no-data"] == ["no data"]
    plt.close(fig)


def test_robot_is_named_in_legends_only_when_robots_differ(golden):
    assert series_labels(golden)[("a", "hardware")] == "a (hardware)"
    two = golden.copy()
    two.loc[two["controller"] == "b", "robot"] = "booster_t1"
    labels = series_labels(two)
    assert labels[("a", "hardware")] == "a (hardware, digit)"
    assert labels[("b", "hardware")] == "b (hardware, booster_t1)"
    metrics = compute_metrics(two)
    fig = rotation_figure(metrics["rotation"], controller_colours(["a", "b"]), labels)
    assert "b (hardware, booster_t1)" in [t.get_text() for t in fig.legends[0].get_texts()]
    plt.close(fig)


def test_headers_carry_units():
    assert column_label("impulse_ns") == "impulse (N·s)"
    assert column_label("velocity_m_s_mean") == "velocity mean (m/s)"
    assert column_label("energy_j_per_m_mean") == "energy mean (J/m)"
    assert column_label("peak_power_w_mean") == "peak power mean (W)"  # a column not in the mapping
    assert column_label("ci_low", {"ci_low": "J50 95 % low (N·s)"}) == "J50 95 % low (N·s)"


def test_tables_sort_numbers_inside_text_by_value():
    conds = ["+x, 214 N, 200 ms", "+x, 79 N, 500 ms", "+x, 79 N, 200 ms", "+x, 100 N, 200 ms", "-x, 79 N, 200 ms"]
    assert sorted(conds, key=natural_key) == ["+x, 79 N, 200 ms", "+x, 79 N, 500 ms", "+x, 100 N, 200 ms",
                                              "+x, 214 N, 200 ms", "-x, 79 N, 200 ms"]
    assert sorted(["0.5 rad/s x 30 s", "0.5 rad/s x 5 s"], key=natural_key)[0] == "0.5 rad/s x 5 s"
    t = pd.DataFrame({"metric": ["b", "a", "a"], "condition": ["1 s", "30 s", "5 s"]})
    assert sort_rows(t, ["metric", "condition"])["condition"].tolist() == ["5 s", "30 s", "1 s"]
