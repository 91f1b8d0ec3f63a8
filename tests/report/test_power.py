"""The power figure: traces from the motor-log copies of hardware walks, mean and band over trials."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from bs4 import BeautifulSoup

from paths import PROTOCOLS
from .conftest import report_soup
from sawbench.campaign import plan_campaign
from sawbench.cli.main import main
from sawbench.records import Store, load_records
from sawbench.report import build_report
from sawbench.report.render.walk_power import PowerTrace, mean_band, note, power_figure, total_power, walk_power_traces

W = 2 * np.pi
PHI = 0.6
B = 4.0
AMPLITUDES = {"r1": 30.0, "r2": 36.0}  # torque amplitude per repeat of controller a


def _log(path, a):
    """Two motors, tau = a sin(wt), omega = B sin(wt + PHI); walk commanded from 1 s to 11 s."""
    t = np.linspace(0.0, 12.0, 24001)
    cols = {"time_s": t}
    for m in ("hip", "knee"):
        cols[f"{m}.torque_nm"] = a * np.sin(W * t)
        cols[f"{m}.velocity_rad_s"] = B * np.sin(W * t + PHI)
    cols["command"] = np.where((t >= 1.0) & (t < 11.0), "walk", "stand")
    pd.DataFrame(cols).to_csv(path, index=False)


def _power_by_hand(t_log, a):
    """Total positive power of the two motors at log time t: 2 max(a B sin(wt) sin(wt + PHI), 0)."""
    return 2 * np.maximum(a * B * np.sin(W * t_log) * np.sin(W * t_log + PHI), 0.0)


@pytest.fixture(scope="module")
def walked(tmp_path_factory):
    """A hardware campaign: two walks of controller a recorded with their motor logs."""
    tmp = tmp_path_factory.mktemp("power")
    c = plan_campaign([PROTOCOLS / "velocity.yaml", PROTOCOLS / "energy.yaml"], ["a"], tmp / "c")
    for rep, a in AMPLITUDES.items():
        log = tmp / f"walk-{rep}.csv"
        _log(log, a)
        main(["record", str(c.path), "--trial", f"velocity-a-1mps-0mps-10s-{rep}", "--set", "distance_m=9.7",
              "--log", str(log)])
    return c


def test_traces_come_from_the_log_copies_and_integrate_to_the_recorded_work(walked):
    records = load_records(walked.path)
    found = walk_power_traces(records, {walked.campaign_id: walked.path})
    assert found.walks == 2 and not found.unreadable
    assert sorted(t.trial_id for t in found.traces) == ["velocity-a-1mps-0mps-10s-r1", "velocity-a-1mps-0mps-10s-r2"]
    with Store.open(walked.path) as st:
        for tr in found.traces:
            rec = st.latest(tr.trial_id)
            assert tr.walk_s == pytest.approx((0.0, 10.0))  # zero at the walk's start (1 s into the log)
            assert tr.time_s[0] == pytest.approx(-1.0)
            a = AMPLITUDES[tr.trial_id[-2:]]
            assert tr.power_w == pytest.approx(_power_by_hand(tr.time_s + 1.0, a), abs=1e-9)
            inside = (tr.time_s >= 0.0) & (tr.time_s <= 10.0)
            # second method: the work sawbench.logs integrated exactly when the walk was recorded
            area = np.trapezoid(tr.power_w[inside], tr.time_s[inside])
            assert area == pytest.approx(rec.positive_work_j, rel=1e-5)


def test_mean_and_band_on_a_common_grid(walked):
    found = walk_power_traces(load_records(walked.path), {walked.campaign_id: walked.path})
    grid, mean, std = mean_band(found.traces, step_s=0.01)
    assert grid[0] == pytest.approx(-1.0) and grid[-1] == pytest.approx(11.0)
    assert np.diff(grid) == pytest.approx(np.full(grid.size - 1, 0.01))
    p1, p2 = _power_by_hand(grid + 1.0, 30.0), _power_by_hand(grid + 1.0, 36.0)
    # the traces are sampled every 0.5 ms: linear interpolation is within 1e-3 W of the curve
    assert mean == pytest.approx((p1 + p2) / 2, abs=2e-3)
    assert std == pytest.approx(np.abs(p1 - p2) / np.sqrt(2), abs=2e-3)  # sample std of two values


def test_grid_is_where_every_trace_has_data():
    a = PowerTrace("t1", "a", "hardware", np.array([-2.0, 0.0, 4.0]), np.array([0.0, 2.0, 6.0]), (0.0, 3.0))
    b = PowerTrace("t2", "a", "hardware", np.array([-1.0, 3.0, 5.0]), np.array([4.0, 4.0, 0.0]), (0.0, 3.0))
    grid, mean, std = mean_band([a, b], step_s=1.0)
    assert grid.tolist() == [-1.0, 0.0, 1.0, 2.0, 3.0, 4.0]
    ya = np.interp(grid, a.time_s, a.power_w)  # [1, 2, 3, 4, 5, 6]
    yb = np.interp(grid, b.time_s, b.power_w)  # [4, 4, 4, 4, 4, 2]
    assert mean.tolist() == pytest.approx(((ya + yb) / 2).tolist())
    assert std.tolist() == pytest.approx((np.abs(ya - yb) / np.sqrt(2)).tolist())
    _, _, one = mean_band([a])
    assert np.isnan(one).all()


def test_total_power_follows_the_work_definition():
    p = np.array([[3.0, -1.0], [-2.0, -2.0]])
    assert total_power(p).tolist() == [3.0, 0.0]
    assert total_power(p, "net").tolist() == [2.0, -4.0]
    assert total_power(p, "absolute").tolist() == [4.0, 4.0]


def test_figure_draws_mean_and_band_per_controller(walked):
    found = walk_power_traces(load_records(walked.path), {walked.campaign_id: walked.path})
    fig = power_figure(found, {"a": "#0072B2"})
    ax = fig.axes[0]
    line = next(ln for ln in ax.lines if ln.get_gid() == "power:a:hardware")
    grid, mean, _ = mean_band(found.traces)
    assert line.get_ydata() == pytest.approx(mean)
    assert line.get_label() == "a (hardware), n = 2"
    assert [c.get_gid() for c in ax.collections if c.get_gid()] == ["band:a:hardware"]
    plt.close(fig)


def test_a_simulated_trace_source_plugs_in(walked):
    records = load_records(walked.path)
    sim = records[records["trial_id"] == "velocity-a-1mps-0mps-10s-r1"].assign(source="sim", log_file=None,
                                                                                trial_id="sim-1")
    both = pd.concat([records, sim], ignore_index=True)
    t = np.linspace(-1.0, 11.0, 121)

    def sim_source(row, folder):
        if row["source"] != "sim":
            return None
        return PowerTrace(row["trial_id"], row["controller"], "sim", t, np.full(t.size, 50.0), (0.0, 10.0))

    from sawbench.report.render.walk_power import hardware_log_trace
    found = walk_power_traces(both, {walked.campaign_id: walked.path}, sources=[hardware_log_trace, sim_source])
    assert sorted((tr.source, tr.trial_id) for tr in found.traces)[-1] == ("sim", "sim-1")
    fig = power_figure(found, {"a": "#0072B2"})
    sim_line = next(ln for ln in fig.axes[0].lines if ln.get_gid() == "power:a:sim")
    assert sim_line.get_label() == "a (sim), n = 1" and set(sim_line.get_ydata()) == {50.0}
    plt.close(fig)


def test_report_shows_the_power_figure_or_says_there_are_no_traces(walked, tmp_path):
    res = build_report([walked.path], tmp_path / "rep", formats=("png",))
    energy = report_soup(res.html.read_text()).find(id="energy")
    assert energy.find(id="fig-power") is not None
    assert "Power traces of 2 of 2 walks" in energy.find(id="power-note").get_text()
    # simulated walks whose traces are not in the campaign folder: no figure, and the report says why
    records = load_records(walked.path)
    records.loc[records["status"] == "done", "source"] = "sim"
    text = note(records, walk_power_traces(records, {}))
    assert text.startswith("No power traces.") and "2 simulated walks have no trace in the campaign folder" in text


def test_an_unreadable_log_is_named_not_dropped(walked, tmp_path):
    import shutil
    copy = tmp_path / "c"
    shutil.copytree(walked.path, copy)
    records = load_records(copy)
    first = records.dropna(subset=["log_file"]).iloc[0]
    (copy / first["log_file"]).write_text("time_s,hip.torque_nm\n0,1\n")
    found = walk_power_traces(records, {walked.campaign_id: copy})
    assert len(found.traces) == 1 and len(found.unreadable) == 1
    assert found.unreadable[0].startswith(first["trial_id"] + ": ")
    assert "Unreadable: " + first["trial_id"] in note(records, found)
