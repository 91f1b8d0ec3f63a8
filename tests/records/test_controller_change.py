"""The controller-change warning compares with what was recorded last, in the forms and in the terminal walk.

The small campaign (tests/conftest.py) runs controllers a and b ABBA per condition: a a a b b b,
then b b b a a a (read off schedule.csv by order).
"""
from __future__ import annotations

import io

from rich.console import Console

from sawbench.records import record_trial
from sawbench.records.controller_change import controller_change, last_recorded
from sawbench.records.session import run_session


def _order(campaign):
    return sorted(campaign.schedule, key=lambda t: t.order)


def test_the_rule(small_campaign):
    a1, a2, a3, b1 = _order(small_campaign)[:4]
    assert controller_change(a2, None, None) is None and controller_change(a2, a1, a1) is None
    change = controller_change(b1, a3, None)
    assert change.now == "b" and change.lines() == [f"Last recorded from this device: a ({a3.trial_id})."]
    change = controller_change(a2, a1, b1)  # this device ran a, someone else ran b since
    assert change.device is None and change.campaign == b1
    change = controller_change(b1, a1, a3)  # both last ran a: said once
    assert change.device == a1 and change.campaign is None


def test_last_recorded_skips_the_stop_rules_records(small_campaign):
    order = _order(small_campaign)
    assert last_recorded(small_campaign) is None
    record_trial(small_campaign, order[3].trial_id, {"fell": "no"})            # b
    record_trial(small_campaign, order[0].trial_id, {"fell": "yes"})           # a: its repeats not run (stop rule)
    assert last_recorded(small_campaign).trial_id == order[0].trial_id


def _walk(campaign, answers, limit):
    out = io.StringIO()
    it = iter(answers)
    run_session(campaign, lambda q: next(it), Console(file=out, width=120), limit=limit)
    return out.getvalue()


def test_the_walk_warns_where_the_controller_changes(small_campaign):
    order = _order(small_campaign)
    text = _walk(small_campaign, ["no", "", ""] * 4, limit=4)  # fell, steps, notes: a a a b
    assert text.count("Controller change") == 1
    before, after = text.split("Controller change: now b")
    assert order[3].trial_id in after.split("\n", 4)[-1] and order[3].trial_id not in before
    assert f"Last recorded from this device: a ({order[2].trial_id})" in after


def test_the_walk_warns_about_a_record_made_elsewhere(small_campaign):
    order = _order(small_campaign)
    b_trial = next(t for t in order if t.controller == "b")
    record_trial(small_campaign, b_trial.trial_id, {"fell": "no"})  # another device, between two walks
    text = _walk(small_campaign, ["no", "", ""], limit=1)  # the walk's first trial is an a trial
    assert "Controller change: now a" in text and f"Last recorded in the campaign: b ({b_trial.trial_id})" in text
