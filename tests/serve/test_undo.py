"""Undoing the fall that triggered the stop rule gives its skipped repeats back.

The campaign (conftest's SMALL_PUSH, controller a): per direction, 79 N then 100 N for 200 ms,
three repeats each, first-failure stop rule. Worked out by hand: a fall at r1 of +x 79 N skips
r2 and r3 of +x 79 N, nothing else.
"""
from __future__ import annotations

from bs4 import BeautifulSoup

from sawbench.campaign import load_campaign
from sawbench.records import Store, import_results, pending_trials, record_trial
from sawbench.serve.navigation import run_queue

from .conftest import csrf_of

R1, R2, R3 = (f"push-a-+x-79N-200ms-r{i}" for i in (1, 2, 3))
NEXT_CONDITION = "push-a-+x-100N-200ms-r1"


def _history(campaign, tid):
    with Store.open(campaign.path) as st:
        return [(r.version, r.status, r.reason) for r in st.history(tid)]


def _queue(campaign):
    with Store.open(campaign.path) as st:
        return [t.trial_id for t in run_queue(campaign, st.current_states())]


def test_an_undone_fall_re_offers_its_repeats_with_a_reason(push_campaign):
    c = load_campaign(push_campaign)
    stored = record_trial(c, R1, {"fell": "yes"})
    assert [(r.trial_id, r.status) for r in stored] == [(R1, "done"), (R2, "not_run"), (R3, "not_run")]
    assert _queue(c)[0] == NEXT_CONDITION
    undo = record_trial(c, R1, {"fell": "no"}, reason="undo of version 1: entered by mistake")
    assert [(r.trial_id, r.version, r.status) for r in undo] == [(R1, 2, "done"), (R2, 2, "pending"),
                                                                  (R3, 2, "pending")]
    for tid in (R2, R3):
        (v1, v2) = _history(c, tid)
        assert v1 == (1, "not_run", None)
        assert v2[:2] == (2, "pending") and f"{R1} is no longer recorded as a fall" in v2[2]
    # offered again, in run order, by the forms' Next and by the terminal walk
    assert _queue(c)[:3] == [R2, R3, NEXT_CONDITION]
    with Store.open(c.path) as st:
        assert [t.trial_id for t in pending_trials(c, st)][:2] == [R2, R3]
    # run now: recorded as usual (no reason to type: the withdrawal gives it)
    (r2,) = record_trial(c, R2, {"fell": "no"})
    assert (r2.version, r2.status, r2.fell) == (3, "done", False) and r2.reason.startswith("run: offered again")
    # a new fall at r2 skips r3 again, saying so
    record_trial(c, R2, {"fell": "yes"}, reason="it did fall")
    assert _history(c, R3)[-1] == (3, "not_run", f"skipped again: stop rule first_failure: {R2} fell")
    assert _queue(c)[0] == NEXT_CONDITION


def test_a_not_run_a_person_entered_is_not_withdrawn(push_campaign):
    c = load_campaign(push_campaign)
    record_trial(c, R1, {"fell": "yes"})
    record_trial(c, R2, {"status": "not_run", "notes": "robot overheated"}, reason="overheated, not the rule")
    record_trial(c, R1, {"fell": "no"}, reason="undo")
    assert _history(c, R2)[-1][:2] == (2, "not_run")  # the person's record stays
    assert _history(c, R3)[-1][:2] == (2, "pending")


def test_the_import_records_a_re_offered_trial_without_a_reason(push_campaign):
    c = load_campaign(push_campaign)
    record_trial(c, R1, {"fell": "yes"})
    record_trial(c, R1, {"fell": "no"}, reason="undo")
    csv = push_campaign / "filled.csv"
    csv.write_text(f"trial_id,fell\n{R2},no\n")
    import_results(c, csv)
    assert _history(c, R2)[-1][:2] == (3, "done")


def test_the_form_says_the_repeats_are_offered_again(push_campaign, client_for):
    c = load_campaign(push_campaign)
    record_trial(c, R1, {"fell": "yes"})
    client = client_for(push_campaign)
    page = client.get(f"/trial/{R1}?undo=1")
    soup = BeautifulSoup(page.text, "html.parser")
    reason = soup.select_one("#f-reason")["value"]
    r = client.post(f"/trial/{R1}", data={"csrf": csrf_of(page.text), "version": "1", "fell": "no", "reason": reason,
                                          "submission_id": "undo-submission-1"})
    assert r.status_code == 200 and r.url.path == f"/trial/{R2}"  # Next leads to the first repeat given back
    notice = " ".join(BeautifulSoup(r.text, "html.parser").select_one("#reoffered-notice").get_text().split())
    assert "no longer skips 2 trial(s)" in notice and R2 in notice and R3 in notice
    s = BeautifulSoup(r.text, "html.parser")
    assert "offered again" in s.select_one("#rerun-note").get_text() and s.select_one("#f-reason") is None
    assert s.select_one("#submit").get_text() == "Record outcome"
    r = client.post(f"/trial/{R2}", data={"csrf": csrf_of(r.text), "version": "2", "fell": "no"},
                    follow_redirects=False)
    assert r.status_code == 303
    assert _history(c, R2)[-1][:2] == (3, "done")
