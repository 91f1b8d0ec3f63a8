"""The report never fails on real data: all falls, all stands, one trial, one impulse level, up to 300 trials.

Every interval the figures draw stays inside its metric's domain and around its point, and a
whole report (every table, figure, the verdict and summary.json) is built for designs drawn
by hypothesis across those edges.
"""
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sawbench.report import build_report_from_records, compute_metrics
from sawbench.report.render import tradeoff
from sawbench.report.stats.core import wilson_interval
from sawbench.report.summary import verdict_problems

from .synth import _frame


@pytest.mark.parametrize("n", range(1, 301))
def test_wilson_bounds_bracket_every_rate_up_to_300_trials(n):
    k = np.arange(n + 1)
    lo, hi = wilson_interval(k, np.full(n + 1, n))
    assert (lo >= 0).all() and (hi <= 1).all()
    points = [tradeoff._point("push_success", "+x", "a", "sim", "estimate", kk / n, lo[kk], hi[kk], n)
              for kk in (0, n)]
    for p in points:  # all falls and all stands: the bar never reaches past its own point
        assert p["low"] <= p["value"] <= p["high"]


def _push(ctrl, levels, per_level, pattern, rng, direction="+x"):
    rows = []
    forces = np.linspace(79, 214, levels) if levels > 1 else [120.0]
    for f in forces:
        for r in range(per_level):
            fell = {"all_fall": True, "all_stand": False}.get(pattern, bool(rng.random() < (f - 60) / 160))
            rows.append(dict(campaign_id="c", trial_id=f"push-{ctrl}-{direction}-{f:.0f}N-r{r}", test="push",
                             controller=ctrl, source="sim", direction=direction, force_n=float(f),
                             duration_ms=300.0, status="done", fell=fell, stop_rule="none"))
    return rows


def _walks(ctrl, n, constant, rng):
    rows = []
    for r in range(n):
        v = 0.95 if constant else 0.95 + 0.03 * rng.standard_normal()
        rows.append(dict(campaign_id="c", trial_id=f"velocity-{ctrl}-r{r}", test="velocity", controller=ctrl,
                         source="sim", status="done", velocity_x_m_s=1.0, velocity_y_m_s=0.0, duration_s=10.0,
                         distance_m=10 * v, positive_work_j=180.0 * 10 * v, work_definition="positive_per_joint",
                         robot_mass_kg=48.0, measures_energy=True))
    return rows


def _rotations(ctrl, n, constant, rng):
    return [dict(campaign_id="c", trial_id=f"rotation-{ctrl}-r{r}", test="rotation", controller=ctrl, source="sim",
                 status="done", omega_rad_s=0.5, duration_s=5.0,
                 angle_error_deg=3.0 if constant else 3.0 + rng.standard_normal(),
                 drift_m=0.0 if constant else abs(0.05 * rng.standard_normal())) for r in range(n)]


side = st.fixed_dictionaries({
    "levels": st.integers(1, 6), "per_level": st.integers(1, 50),
    "pattern": st.sampled_from(["all_fall", "all_stand", "mixed"]),
    "walks": st.integers(0, 4), "rotations": st.integers(0, 4), "constant": st.booleans()})


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(a=side, b=side, seed=st.integers(0, 2**16))
@pytest.mark.slow
def test_a_report_is_built_for_any_design(tmp_path_factory, a, b, seed):
    rng = np.random.default_rng(seed)
    rows = []
    for ctrl, d in (("a", a), ("b", b)):
        rows += _push(ctrl, d["levels"], d["per_level"], d["pattern"], rng)
        rows += _walks(ctrl, d["walks"], d["constant"], rng)
        rows += _rotations(ctrl, d["rotations"], d["constant"], rng)
    records = _frame(rows)
    res = build_report_from_records(records, tmp_path_factory.mktemp("any") / "rep", parallel=False)
    doc = res.summary_doc
    assert res.html.exists() and verdict_problems(doc["verdict"]) == []
    # no J50 is ever a point beyond the impulses its side was tested at
    tested = records.groupby("controller")["force_n"].agg(["min", "max"]) * 0.3
    for r in doc["verdict"]:
        if r["metric"] == "push_impulse_tolerance":
            for s in ("a", "b"):
                ctrl = r[s].split(" (")[0]
                if r[f"bound_{s}"] is None and r[f"value_{s}"] is not None:
                    assert tested.loc[ctrl, "min"] - 1e-9 <= r[f"value_{s}"] <= tested.loc[ctrl, "max"] + 1e-9
    points = tradeoff.panel_data(compute_metrics(records), records)
    est = points[points["kind"] == "estimate"]
    bounded = est.dropna(subset=["low", "high"])
    assert (bounded["low"] <= bounded["value"] + 1e-12).all() and (bounded["value"] <= bounded["high"] + 1e-12).all()
    success = est[est["metric"] == "push_success"]
    assert success[["low", "high"]].apply(lambda c: c.dropna().between(0, 1).all()).all()
    assert all(math.isfinite(v) for v in est["value"])
    pd.read_csv(res.tables["verdict"])  # the CSV reads back
