"""The reward audit from the physics: a simulated trial run again, every term at 50 Hz."""
from __future__ import annotations

import pytest

from sawbench.envs.audit import NO_SETPOINTS, replay_audit
from sawbench.report.render.reward_audit import audit_trial
from sawbench.reward.audit import audit_trace
from sawbench.sim.trace import load_trial_trace
from sim_campaigns import simulate_biped

PUSH = """\
schema_version: 2
test: push
name: push
directions: ["+x"]
forces:
  - force_n: 79
durations_ms: [200]
trials_per_condition: 1
stop_rule: first_failure
order: ascending_impulse
rope_height_m: 1.22
settle_s: 1.0
recovery_window_s: 2.0
sim: {init_qpos_noise: 0.002, push_onset_jitter_s: 0.2, friction_range: [0.9, 1.1]}
"""
TRIAL = "push-default-+x-79N-200ms-r1"


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    camp, _ = simulate_biped(tmp_path_factory.mktemp("audit"), {"push.yaml": PUSH}, seed=5)
    return camp


def test_the_replay_is_the_same_trial_and_audits_every_term(campaign):
    audit = replay_audit(campaign, TRIAL)
    assert audit["source"] == "physics" and audit["replay_matches_trace"] and audit["replay_end_gap_m"] < 1e-6
    assert audit["dt_s"] == 0.02
    # the default controller commands torques: only the action difference has no input
    assert audit["missing"] == {"action_difference": NO_SETPOINTS}
    terms = audit["trial"]["terms"]
    assert all(v is not None for k, v in terms.items() if k != "action_difference")
    assert audit["phases"]["after_push"]["steps"] > 0 and audit["phases"]["standing"]["steps"] > 0
    # the terms a trace also gives agree with the trace's audit on the same 20 ms grid (the trace
    # takes the row at or before a grid time, the replay the period ending at or after it)
    from_trace = audit_trial(campaign, TRIAL)
    for name in ("x_velocity", "y_velocity", "yaw_orientation", "base_height", "feet_contact", "torque"):
        assert terms[name] == pytest.approx(from_trace["trial"]["terms"][name], abs=2e-3), name
    assert abs(audit["trial"]["steps"] - from_trace["trial"]["steps"]) <= 1


def test_the_trace_audit_reads_the_control_grid_whatever_the_traces_row_period(campaign):
    tr = load_trial_trace(campaign, TRIAL)
    assert tr.meta["full_rows_every_s"] == pytest.approx(0.01)        # the biped's 500 Hz controller
    a = audit_trace(tr.columns, tr.meta)
    b = audit_trace(tr.columns, {**tr.meta, "full_rows_every_s": 0.02})
    assert a["dt_s"] == b["dt_s"] == 0.02
    assert a["trial"]["terms"] == b["trial"]["terms"]
    # on the trace's own 10 ms grid the sparse airtime term's mean would halve: not the reward's rate
    c = audit_trace(tr.columns, tr.meta, dt_s=None)
    assert c["dt_s"] == pytest.approx(0.01) and c["trial"]["steps"] == pytest.approx(2 * a["trial"]["steps"], abs=2)
