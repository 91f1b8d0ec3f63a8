"""Figures, checked on the data handed to matplotlib (not on pixels)."""
import matplotlib.pyplot as plt
import numpy as np
import pytest

from sawbench.report import compute_metrics
from sawbench.report.figures import (
    OKABE_ITO,
    controller_colours,
    push_grid_figure,
    rotation_figure,
    success_impulse_figure,
    walk_figure,
)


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
        assert len(untested) == n and all(p.get_hatch() for p in untested)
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
    err = bars.errorbar.lines[2][0].get_segments()
    # std error bars: 1 deg at 1 s; none (std undefined) at 5 s
    assert err[0][1][1] - err[0][0][1] == pytest.approx(2 * 1.0)
    assert err[1][1][1] - err[1][0][1] == pytest.approx(0.0)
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
