"""The trade-off figure: panel values and intervals against hand computation, no empty panels."""
import math
import statistics

import matplotlib.pyplot as plt
import pytest
from bs4 import BeautifulSoup

from sawbench.report import build_report_from_records, compute_metrics
from sawbench.report.render.figures import controller_colours
from sawbench.report.verdict.compare import mean_t_interval
from sawbench.report.metrics.registry import METRIC_IDS
from sawbench.report.render.tradeoff import median_interval, panel_data, render_tradeoff, tradeoff_panels

from .conftest import load_golden, report_soup

Z = 1.959963984540054
T975 = {1: 12.706204736174707, 2: 4.302652729911275}  # t quantiles (0.975; 1 and 2 degrees of freedom)


def wilson(k, n):
    """The Wilson score interval written out from its formula."""
    p = k / n
    centre = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    half = Z / (1 + Z * Z / n) * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


@pytest.fixture(scope="module")
def golden():
    return load_golden()


@pytest.fixture(scope="module")
def points(golden):
    return panel_data(compute_metrics(golden), golden)


def _pt(points, metric, group, ctrl, src="hardware"):
    sel = points[(points["metric"] == metric) & (points["group"] == group) & (points["controller"] == ctrl)
                 & (points["source"] == src)]
    assert len(sel) == 1, (metric, group, ctrl, src)
    return sel.iloc[0]


def _run(golden, test, ctrl, src="hardware"):
    g = golden
    return g[(g["test"] == test) & (g["controller"] == ctrl) & (g["source"] == src) & (g["status"] == "done")]


def test_push_success_is_pooled_over_shared_conditions_with_wilson(golden, points):
    run = _run(golden, "push", "a")
    # +x: b ran 100 N and 150 N at 200 ms only, so a's 400 ms pushes are left out of both;
    # -x: a alone pushed there, so all of its -x pushes count
    shared = {"+x": run[(run["direction"] == "+x") & (run["duration_ms"] == 200)], "-x": run[run["direction"] == "-x"]}
    for d, sub in shared.items():
        n, k = len(sub), int((sub["fell"].astype(str).str.lower() == "false").sum())
        p = _pt(points, "push_success", d, "a")
        assert (p["n"], p["value"]) == (n, pytest.approx(k / n))
        assert (p["low"], p["high"]) == pytest.approx(wilson(k, n), abs=1e-12)
    assert (_pt(points, "push_success", "+x", "a")["n"], _pt(points, "push_success", "+x", "b")["n"]) == (8, 7)


def test_push_success_panel_matches_the_verdict_values(golden, points):
    from sawbench.report.build import compute_verdict

    row = next(r for r in compute_verdict(golden) if r["metric"] == "push_success")
    assert row["a"] == "a (hardware)" and row["b"] == "b (hardware)"
    assert _pt(points, "push_success", "+x", "a")["value"] == pytest.approx(row["value_a"])
    assert _pt(points, "push_success", "+x", "b")["value"] == pytest.approx(row["value_b"])


def test_tolerance_points_come_from_the_pooled_fit_or_its_bracket(golden, points):
    tol = compute_metrics(golden)["impulse_tolerance"]
    fit = tol[(tol["controller"] == "a") & (tol["direction"] == "+x") & tol["duration_ms"].isna()].iloc[0]
    p = _pt(points, "push_impulse_tolerance", "+x", "a")
    assert p["kind"] == "estimate" and p["value"] == fit["impulse_ns_50"]
    assert math.isnan(p["low"]) and math.isnan(fit["ci_low"])  # unbounded Fieller interval: no bar, not 0
    # -x: a never fell (4 of 4 at 20 N·s); J50 is at least the largest impulse survived
    b = _pt(points, "push_impulse_tolerance", "-x", "a")
    assert (b["kind"], b["value"]) == ("at_least", 20.0)
    # b's fit has too few levels and no bracket: no point at all, rather than a made-up one
    assert points[(points["metric"] == "push_impulse_tolerance") & (points["controller"] == "b")].empty


def test_means_carry_the_t_interval_from_the_trials(golden, points):
    rot = _run(golden, "rotation", "a")
    one = rot[rot["duration_s"] == 1.0]
    errs = one["angle_error_deg"].abs().tolist()
    m, s, n = statistics.mean(errs), statistics.stdev(errs), len(errs)
    p = _pt(points, "rotation_abs_error_deg", "1 s", "a")
    assert p["value"] == pytest.approx(m)
    assert (p["low"], p["high"]) == pytest.approx((m - T975[n - 1] * s / math.sqrt(n), m + T975[n - 1] * s / math.sqrt(n)))
    vel = _run(golden, "velocity", "a", "sim")
    v = (vel["distance_m"] / vel["duration_s"] - 1.0).abs().tolist()  # |velocity error| of each walk
    p = _pt(points, "velocity_abs_error_m_s", "all", "a", "sim")
    half = T975[1] * statistics.stdev(v) / math.sqrt(2)
    low = max(0.0, statistics.mean(v) - half)  # an interval of a quantity that cannot be negative stays >= 0
    assert (p["value"], p["low"], p["high"]) == pytest.approx((statistics.mean(v), low, statistics.mean(v) + half))


def test_a_median_panel_uses_order_statistics():
    # n = 9: P(B <= 1) = 10 / 512 <= 0.025 < P(B <= 2), so k = 2: [x_(2), x_(8)]
    values = [5.0, 1.0, 9.0, 3.0, 7.0, 2.0, 8.0, 4.0, 6.0]
    assert median_interval(values) == (2.0, 8.0)
    assert all(math.isnan(x) for x in median_interval([1.0, 2.0, 3.0, 4.0, 5.0]))  # 2 / 32 > 0.05: none


def test_single_trial_has_no_interval():
    assert all(math.isnan(x) for x in mean_t_interval(10.0, float("nan"), 1))
    assert mean_t_interval(2.0, 1.0, 2) == pytest.approx((2.0 - T975[1] / math.sqrt(2), 2.0 + T975[1] / math.sqrt(2)))


def test_panels_mark_the_better_direction_and_have_data(golden):
    tables = compute_metrics(golden)
    panels = tradeoff_panels(tables, controller_colours(["a", "b"]), records=golden)
    metrics = [m for m, _ in panels]
    assert metrics == [m for m in METRIC_IDS if m in metrics]
    assert set(metrics) == set(METRIC_IDS)  # the golden campaign has every metric, mass included
    expected = {"push_impulse_tolerance": "better ↑", "push_success": "better ↑", "rotation_drift_m": "better ↓",
                "energy_j_per_m": "better ↓", "velocity_abs_error_m_s": "better ↓"}
    for metric, fig in panels:
        ax = fig.axes[0]
        better = [t.get_text() for t in ax.texts if t.get_gid() == "better"]
        assert better and better[0] == expected.get(metric, better[0]), metric
        drawn = [line for line in ax.lines if (line.get_gid() or "").startswith(metric + ":")]
        drawn += [c for c in ax.collections if (c.get_gid() or "").startswith(metric + ":")]
        assert drawn, f"{metric} panel is empty"
        plt.close(fig)


def test_n1_point_is_labelled_and_has_no_bar(golden):
    tables = compute_metrics(golden)
    fig = dict(tradeoff_panels(tables, controller_colours(["a", "b"]), records=golden))["rotation_drift_m"]
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.texts if t.get_gid() == "note"] == ["n = 1"]
    # three points (a 1 s, a 5 s, b 1 s), two of them with an interval
    bars = [c for c in ax.containers if c.has_yerr]
    assert len(ax.containers) == 3 and len(bars) == 2
    plt.close("all")


def test_a_campaign_with_one_test_gets_only_its_panels(golden, tmp_path):
    vel = golden[golden["test"] == "velocity"]
    tables = compute_metrics(vel)
    entries, written = render_tradeoff(tables, tmp_path, controller_colours(["a", "b"]), formats=("svg",),
                                       records=vel)
    # velocity trials carry positive work: velocity, energy and cost of transport, nothing else
    assert [e["metric"] for e in entries] == ["velocity_abs_error_m_s", "energy_j_per_m", "cost_of_transport"]
    assert sorted(p.name for p in written) == sorted(f"tradeoff-{e['metric']}.svg" for e in entries)
    assert not list(tmp_path.glob("*.png"))  # drawn for the HTML only, then removed
    assert all(e["src"].startswith("data:image/png;base64,") for e in entries)
    assert render_tradeoff(compute_metrics(golden[golden["test"] == "none"]), tmp_path, {}) == ([], [])


def test_report_shows_the_panels_in_the_verdict_section(golden, tmp_path):
    res = build_report_from_records(golden, tmp_path, formats=("png", "svg"))
    soup = report_soup(res.html.read_text())
    imgs = soup.find(id="verdict").select("figure.tradeoff img")
    assert [i["id"] for i in imgs] == [f"panel-{m}" for m in METRIC_IDS]
    assert {p.name for p in res.figures} >= {f"tradeoff-{m}.{f}" for m in METRIC_IDS for f in ("png", "svg")}
