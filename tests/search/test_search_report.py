"""The report of a searched push campaign: forces from the records, the search's posterior in
``impulse_tolerance``, warnings, the search-path figure, and the command-line round trip."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from sawbench.campaign import plan_campaign
from sawbench.cli.main import app
from sawbench.records import Store, load_records
from sawbench.report import build_report, compute_metrics
from sawbench.report.build import load_campaign_records
from sawbench.report.metrics.checks import report_warnings as warnings_table
from sawbench.report.render.search_figures import final_f50, search_path_figure, search_paths
from sawbench.report.metrics.search_tolerance import SEARCH_METHOD, search_protocols
from sawbench.report.metrics.tolerance import METHOD
from sawbench.search import SearchDesign, search_force_range
from sawbench.sim import runner

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic_push import synthetic_trial, write_protocol  # noqa: E402


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    """A simulated search campaign on the synthetic robot (some searches converge early)."""
    tmp = tmp_path_factory.mktemp("searched")
    mp = pytest.MonkeyPatch()
    mp.setattr(runner, "execute_trial", synthetic_trial)
    try:
        c = plan_campaign([write_protocol(tmp)], ["a"], tmp / "c", seed=3, simulation=True)
        runner.simulate_campaign(c.path, controller="default")
    finally:
        mp.undo()
    return c


def history_from_store(campaign, direction, duration_ms):
    """(force, stood) of one search, read straight from the store in step order."""
    with Store.open(campaign.path) as st:
        recs = st.current()
    slots = sorted((t for t in campaign.schedule if t.direction == direction and t.duration_ms == duration_ms),
                   key=lambda t: t.search_step)
    return [(recs[t.trial_id].measured_force_n, not recs[t.trial_id].fell) for t in slots
            if recs[t.trial_id].status == "done"]


def test_the_frame_takes_a_search_trials_force_from_its_record(searched):
    from sawbench.report.metrics.frame import prepare
    df = prepare(load_records(searched.path), "push")
    run = df[df["status"] == "done"]
    assert run["force_n"].notna().all()
    assert np.allclose(run["force_n"], run["measured_force_n"])
    assert np.allclose(run["impulse_ns"], run["force_n"] * run["duration_ms"] / 1000.0)


def test_tolerance_rows_of_searched_conditions_give_the_searchs_posterior(searched):
    records, metas = load_campaign_records([searched.path])
    tol = compute_metrics(records, searches=search_protocols(metas))["impulse_tolerance"]
    protocol = searched.protocols["search"]
    per = tol[tol["duration_ms"].notna()]
    assert len(per) == 4
    for r in per.itertuples(index=False):
        design = SearchDesign.replay(protocol.search, r.duration_ms, search_force_range(protocol, r.duration_ms),
                                     history_from_store(searched, r.direction, r.duration_ms))
        est = design.estimate()
        assert r.method == SEARCH_METHOD and "QUEST+" in r.method and r.status == "ok"
        assert r.impulse_ns_50 == pytest.approx(est.j50_ns) and r.impulse_ns_90 == pytest.approx(est.j90_ns)
        assert (r.ci_low, r.ci_high) == pytest.approx((est.ci_low_ns, est.ci_high_ns))
        assert (r.ci90_low, r.ci90_high) == pytest.approx((est.ci90_low_ns, est.ci90_high_ns))
        assert r.search_stopped == est.stopped and r.search_stopped in ("converged", "budget")
        assert r.ci_low <= r.impulse_ns_50 <= r.ci_high
    # the rows pooled over durations stay logistic fits, and so does everything without the protocols
    assert set(tol.loc[tol["duration_ms"].isna(), "method"]) == {METHOD}
    plain = compute_metrics(records)["impulse_tolerance"]
    assert set(plain["method"]) == {METHOD} and plain["search_stopped"].isna().all()


def test_unneeded_slots_are_not_warned_about_but_pending_ones_are(searched, tmp_path):
    records = load_records(searched.path)
    assert (records["status"] == "not_run").any()
    warn = warnings_table(records)
    assert warn.empty or not warn["category"].eq("stop-rule truncation").any()
    # a search still to run: its slots are pending and named as a search condition
    c = plan_campaign([write_protocol(tmp_path)], ["a"], tmp_path / "p", simulation=True)
    pending = warnings_table(load_records(c.path))
    assert set(pending["category"]) == {"incomplete condition"}
    assert "+x, search, 200 ms" in set(pending["condition"])
    assert pending["message"].str.startswith("7 of 7 planned trials").all()


def test_the_push_table_counts_each_search_push_at_its_force(searched):
    push = compute_metrics(load_records(searched.path))["push"]
    assert push["force_n"].notna().all()
    with Store.open(searched.path) as st:
        done = [r for r in st.current().values() if r.status == "done"]
    assert push["trials"].sum() == len(done)
    assert push["successes"].sum() == sum(not r.fell for r in done)


def test_the_search_path_figure_draws_each_push_and_the_final_f50(searched):
    records, metas = load_campaign_records([searched.path])
    tol = compute_metrics(records, searches=search_protocols(metas))["impulse_tolerance"]
    paths = search_paths(records)
    fig = search_path_figure(paths, final_f50(tol), "a", "sim")
    lines = {a.get_gid(): a for ax in fig.axes for a in ax.get_lines() if a.get_gid()}
    points = {c.get_gid(): c for ax in fig.axes for c in ax.collections if c.get_gid()}
    assert [ax.get_title() for ax in fig.axes] == ["push +x", "push -y"]
    for d in ("+x", "-y"):
        for dur in (200.0, 300.0):
            hist = history_from_store(searched, d, dur)
            line = lines[f"path:{d}:{dur:g}"]
            assert list(line.get_xdata()) == list(range(1, len(hist) + 1))
            assert list(line.get_ydata()) == [f for f, _ in hist]
            fell = sorted(f for f, ok in hist if not ok)
            assert sorted(points[f"fell:{d}:{dur:g}"].get_offsets()[:, 1].tolist()) == fell
            row = tol[(tol["direction"] == d) & (tol["duration_ms"] == dur)].iloc[0]
            assert lines[f"f50:{d}:{dur:g}"].get_ydata()[0] == pytest.approx(row["impulse_ns_50"] / (dur / 1000.0))


def test_the_report_marks_the_method_and_shows_the_search_path(searched, tmp_path):
    result = build_report([searched.path], tmp_path / "r", parallel=False)
    doc = json.loads(result.summary.read_text())
    rows = [r for r in doc["impulse_tolerance"] if r["duration_ms"] is not None]
    assert rows and all(r["method"] == SEARCH_METHOD and r["search_stopped"] for r in rows)
    assert (tmp_path / "r" / "figures" / "push-search-a-sim.png").exists()
    assert "Adaptive search path" in result.html.read_text()


SMALL = """\
test: push
name: push-search-small
directions: ["+x"]
forces: [{force_n: 79}, {force_n: 214}]
durations_ms: [300]
settle_s: 1.0
recovery_window_s: 2.0
search: {budget: 3, min_trials: 3, stop_width_ns: 2.0}
"""


def test_simulate_then_report_on_the_embedded_biped(tmp_path):
    """The issue's done-when check, on one direction and duration to stay small."""
    proto = tmp_path / "small.yaml"
    proto.write_text(SMALL)
    cli = CliRunner()
    sim = cli.invoke(app, ["simulate", str(proto), "--out", str(tmp_path / "c"), "--no-progress", "--no-traces"])
    assert sim.exit_code == 0, sim.output
    assert "simulated 3 trial(s) of 3" in sim.output
    rep = cli.invoke(app, ["report", str(tmp_path / "c"), "--out", str(tmp_path / "r")])
    assert rep.exit_code == 0, rep.output
    doc = json.loads((tmp_path / "r" / "summary.json").read_text())
    (row,) = [r for r in doc["impulse_tolerance"] if r["duration_ms"] == 300.0]
    assert row["direction"] == "+x" and row["method"] == SEARCH_METHOD and row["search_stopped"] == "budget"
    assert row["trials"] == 3 and 79 * 0.3 <= row["impulse_ns_50"] <= 214 * 0.3
    assert row["ci_low"] <= row["impulse_ns_50"] <= row["ci_high"] and math.isfinite(row["ci_high"])
