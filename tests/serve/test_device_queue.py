"""The device chooses the next trial as the server does: db.js's run queue against navigation.run_queue.

Both are given the same recorded states; the scenarios cover the first-failure and escalation stop
rules, an aborted trial offered again after its condition, an entry still waiting on the device,
and a fall taken back (its not-run records offered again). db.js runs in Chromium, alone on a blank
page; the plan and states are what /offline/campaign.json and /offline/states.json serve.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from sawbench.campaign import load_campaign, plan_campaign
from sawbench.records import Store, record_trial
from sawbench.serve.navigation import Scope, run_queue

pytestmark = pytest.mark.browser

DB_JS = (Path(__file__).parents[2] / "reports" / "templates" / "serve" / "db.js").read_text()
ESCALATION = """\
test: push
name: push
directions: ["+x", "-y"]
forces: [{force_n: 60}, {force_n: 80}, {force_n: 100}]
durations_ms: [200]
trials_per_condition: 2
stop_rule: escalation
"""


@pytest.fixture(scope="module")
def device(browser):
    page = browser.new_page()
    page.set_content("<!DOCTYPE html><html><body></body></html>")
    page.add_script_tag(content=DB_JS)
    yield page
    page.close()


def _both(device, client, campaign, scope=Scope(), queued=()):
    """(the device's run queue, the server's) for the campaign's current records (+ entries still on the device)."""
    plan = client.get("/offline/campaign.json").json()
    states = client.get("/offline/states.json").json()["states"]
    on_device = device.evaluate("""([plan, states, queue, scope]) =>
        SawbenchDB.runQueue(plan, SawbenchDB.provisional(states, queue), scope).map(t => t.id)""",
                                [plan, states, [{"trial": t, "fields": list(v.items())} for t, v in queued],
                                 {"test": scope.test, "controller": scope.controller}])
    with Store.open(campaign.path) as st:
        server = [t.trial_id for t in run_queue(campaign, st.current_states(), scope)]
    return on_device, server


def test_first_failure_aborts_scopes_and_waiting_entries(device, client_for, mixed_campaign):
    c = load_campaign(mixed_campaign)
    client = client_for(mixed_campaign)
    rows = sorted(c.schedule, key=lambda t: t.order)
    d, s = _both(device, client, c)
    assert d == s and len(d) == len(rows)
    record_trial(c, rows[0].trial_id, {"fell": "yes"})          # a's first repeat falls: two skipped
    record_trial(c, rows[3].trial_id, {"status": "aborted"})     # b's first repeat aborted: offered again later
    record_trial(c, rows[4].trial_id, {"fell": "no"})
    for scope in (Scope(), Scope(controller="b"), Scope("rotation"), Scope("push", "a")):
        d, s = _both(device, client, c, scope)
        assert d == s, scope
    # an entry waiting on the device counts as recorded there: b's last repeat falls (nothing left to skip)
    d, _ = _both(device, client, c, queued=[(rows[5].trial_id, {"fell": "yes"})])
    record_trial(c, rows[5].trial_id, {"fell": "yes"})
    assert d == _both(device, client, c)[1]
    # a fall taken back: its repeats are offered again, on the device before the server has the correction
    d, _ = _both(device, client, c, queued=[(rows[0].trial_id, {"fell": "no"})])
    record_trial(c, rows[0].trial_id, {"fell": "no"}, reason="undo")
    assert d == _both(device, client, c)[1] and d[:2] == [rows[1].trial_id, rows[2].trial_id]


def test_escalation(device, client_for, tmp_path):
    (tmp_path / "esc.yaml").write_text(ESCALATION)
    c = plan_campaign([tmp_path / "esc.yaml"], ["a"], tmp_path / "c")
    client = client_for(c.path)
    rows = sorted(c.schedule, key=lambda t: t.order)
    record_trial(c, rows[0].trial_id, {"fell": "no"})
    record_trial(c, rows[2].trial_id, {"fell": "yes"})  # +x 80 N falls: its repeat and +x 100 N are skipped
    d, s = _both(device, client, c)
    assert d == s and rows[1].trial_id in d and rows[3].trial_id not in d and rows[4].trial_id not in d
