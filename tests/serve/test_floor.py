"""On the lab floor, in a real headless Chromium: no entry is lost, and nothing is recorded twice.

- a restart of ``serve`` between opening and submitting a form records the entry (the CSRF
  secret and the token are the campaign's, not the process's), also when the submit is
  made while the server is down;
- a double submit (a double tap, two identical POSTs, a form re-sent without the script)
  gives one version;
- an aborted trial is offered again after its condition; a draft survives a reload.

The connection cut for real (a TCP proxy) is in test_offline.py; the first screen at phone
and tablet sizes in test_layout.py.
"""
from __future__ import annotations

import pytest

from sawbench.campaign import load_campaign
from sawbench.records import Store, record_trial
from sawbench.serve import create_app

from .conftest import live_server

pytestmark = pytest.mark.browser

T1 = "push-a-+x-79N-200ms-r1"
T2 = "push-a-+x-79N-200ms-r2"


def _versions(campaign, trial_id: str) -> list:
    with Store.open(campaign) as st:
        return st.history(trial_id)


def _count(campaign) -> int:
    with Store.open(campaign) as st:
        return st.count()


def _fill_push(page, fell: str, steps: str = "") -> None:
    page.locator(f"#field-fell label:has(input[value={fell}])").click()
    if steps:
        page.fill("#f-steps_taken", steps)


def test_a_serve_restart_between_opening_and_submitting_records_the_entry(browser, push_campaign):
    def app():  # a new process's app: nothing carried over but the campaign folder
        return create_app(push_campaign, require_token=True)

    first = app()
    token = first.state.token
    with live_server(first) as url:
        port = int(url.rsplit(":", 1)[1])
        context = browser.new_context()
        page = context.new_page()
        page.goto(f"{url}/trial/{T1}?token={token}")  # the address opened once per device
        # the device keeps the campaign (its worker and its pages) before the server goes away:
        # without that copy a submit made while the server is down has no page to go on to
        page.wait_for_selector("body[data-ready='1'][data-worker='1'][data-offline-ready='1']", timeout=30_000)
        _fill_push(page, "no", "1")
    second = app()
    assert second.state.token == token  # the token is the campaign's: the tablet's cookie still works
    with live_server(second, port=port):
        page.click("#submit")
        page.wait_for_selector(f"#flash[data-trial-id='{T1}']", timeout=30_000)
        page.wait_for_selector("body[data-ready='1']", timeout=30_000)  # the page's script took the form
        assert page.locator("#trial-id").inner_text() == T2
        _fill_push(page, "no")
    # submitted while the server is down: kept on the device (the page goes on), sent when it is back
    page.click("#submit")
    page.wait_for_selector(f"#queued-flash:not([hidden]):has-text('{T2}')", timeout=30_000)
    with live_server(app(), port=port):
        page.reload()
        page.wait_for_selector("#net-state[data-waiting='0']", timeout=30_000)
        context.close()
    assert [(r.version, r.steps_taken) for r in _versions(push_campaign, T1)] == [(1, 1)]
    assert [(r.version, r.fell) for r in _versions(push_campaign, T2)] == [(1, False)]


def test_a_double_submit_gives_one_version(browser, push_campaign):
    with live_server(create_app(push_campaign, require_token=False)) as url:
        context = browser.new_context()
        page = context.new_page()
        # a double tap on Record
        page.goto(f"{url}/trial/{T1}")
        _fill_push(page, "no")
        page.dblclick("#submit")
        page.wait_for_selector(f"#flash[data-trial-id='{T1}']")
        # two identical POSTs at once (a retry racing the first): one stores, both get its answer
        assert page.locator("#trial-id").inner_text() == T2
        _fill_push(page, "no", "3")
        answers = page.evaluate("""async () => {
            const f = document.getElementById('outcome-form');
            const send = () => fetch(f.action, {method: 'POST', body: new FormData(f), credentials: 'same-origin'});
            const rs = await Promise.all([send(), send()]);
            return rs.map(r => [r.status, new URL(r.url).search]); }""")
        sid = page.locator("input[name=submission_id]").input_value()
        assert answers == [[200, f"?done={sid}"]] * 2
        context.close()
        # without the script: the browser posts the same form twice (a double tap, a re-sent page)
        context = browser.new_context(java_script_enabled=False)
        page = context.new_page()
        t3 = "push-a-+x-79N-200ms-r3"
        page.goto(f"{url}/trial/{t3}")
        form = {n: page.locator(f"#outcome-form input[name={n}]").input_value()
                for n in ("csrf", "version", "submission_id")}
        for _ in range(2):
            r = context.request.post(f"{url}/trial/{t3}", multipart={**form, "fell": "no"}, max_redirects=0)
            assert r.status == 303 and r.headers["location"] == f"/next?done={form['submission_id']}"
        context.close()
    for tid, steps in ((T1, None), (T2, 3), ("push-a-+x-79N-200ms-r3", None)):
        (only,) = _versions(push_campaign, tid)
        assert (only.version, only.steps_taken) == (1, steps)
    assert _count(push_campaign) == 3


def test_a_rerun_of_an_aborted_trial_is_offered_after_its_condition(browser, push_campaign):
    c = load_campaign(push_campaign)
    record_trial(c, T1, {"status": "aborted", "notes": "rope slipped"})
    with live_server(create_app(push_campaign, require_token=False)) as url:
        page = browser.new_page()
        order = []
        page.goto(f"{url}/next")
        while len(order) < 4:
            order.append(page.locator("#trial-id").inner_text())
            _fill_push(page, "no")
            page.click("#submit")
            page.wait_for_selector(f"#flash[data-trial-id='{order[-1]}']")
        page.close()
    # r2 and r3 of the condition first, then the aborted r1 again, then the next condition
    assert order == [T2, "push-a-+x-79N-200ms-r3", T1, "push-a-+x-100N-200ms-r1"]
    aborted, rerun = _versions(push_campaign, T1)
    assert (aborted.status, rerun.status, rerun.reason) == ("aborted", "done", "re-run after abort")


def test_a_draft_survives_a_reload_and_is_cleared_by_the_save(browser, push_campaign):
    with live_server(create_app(push_campaign, require_token=False)) as url:
        context = browser.new_context()
        page = context.new_page()
        page.goto(f"{url}/trial/{T1}")
        _fill_push(page, "yes", "4")
        page.locator("#more-entry summary").click()
        page.fill("#f-notes", "stumbled, caught by the harness")
        page.reload()  # a crash of the tab, a slip of the thumb
        page.wait_for_selector("#send-state:has-text('Draft restored')")
        assert page.locator("#field-fell input[value=yes]").is_checked()
        assert page.locator("#f-steps_taken").input_value() == "4"
        assert page.locator("#f-notes").input_value() == "stumbled, caught by the harness"
        campaign_id = page.evaluate("document.body.dataset.campaign")
        key = f"sawbench:draft:{campaign_id}|{T1}"  # kept against the trial, whatever its record's version
        assert page.evaluate(f"localStorage.getItem('{key}') !== null")
        page.click("#submit")
        page.wait_for_selector(f"#flash[data-trial-id='{T1}']")
        assert page.evaluate(f"localStorage.getItem('{key}')") is None
        page.goto(f"{url}/trial/{T1}")  # now a correction form (version 1): nothing restored over the record
        assert page.locator("#send-state").is_hidden()
        context.close()
    (only,) = _versions(push_campaign, T1)
    assert (only.fell, only.steps_taken, only.notes) == (True, 4, "stumbled, caught by the harness")
