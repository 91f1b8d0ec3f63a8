"""On the lab floor, in a real headless Chromium: no entry is lost, and the next action is on the first screen.

- a submit made offline is queued in the browser and recorded exactly once when the
  connection returns; an answer lost on the way back is replayed and still records once;
- a restart of ``serve`` between opening and submitting a form records the entry (the CSRF
  secret and the token are the campaign's, not the process's), also when the submit is
  made while the server is down;
- a double submit (a double tap, two identical POSTs, a form re-sent without the script)
  gives one version;
- at 390×844, 768×1024 and 1024×768 the settings, the outcome controls and the Record
  button are inside the viewport without scrolling (bounding boxes), and a refused save
  puts its summary on the first screen and the focus on the first bad field.
"""
from __future__ import annotations

import json

import pytest

from sawbench.campaign import load_campaign
from sawbench.records import Store, record_trial
from sawbench.serve import create_app

from .conftest import live_server

pytestmark = pytest.mark.browser

T1 = "push-a-+x-79N-200ms-r1"
T2 = "push-a-+x-79N-200ms-r2"
VIEWPORTS = {"phone": (390, 844), "tablet-portrait": (768, 1024), "tablet-landscape": (1024, 768)}


def _versions(campaign, trial_id: str) -> list:
    with Store.open(campaign) as st:
        return st.history(trial_id)


def _count(campaign) -> int:
    with Store.open(campaign) as st:
        return st.count()


def _queue(page) -> list:
    """The offline queue the page's script keeps in localStorage."""
    campaign_id = page.evaluate("document.body.dataset.campaign")
    return json.loads(page.evaluate(f"localStorage.getItem('sawbench:queue:{campaign_id}') || '[]'"))


def _fill_push(page, fell: str, steps: str = "") -> None:
    page.locator(f"#field-fell label:has(input[value={fell}])").click()
    if steps:
        page.fill("#f-steps_taken", steps)


def test_an_offline_submit_is_queued_and_recorded_once_on_reconnection(browser, push_campaign):
    with live_server(create_app(push_campaign, require_token=False)) as url:
        context = browser.new_context(viewport={"width": 390, "height": 844})
        page = context.new_page()
        page.goto(f"{url}/trial/{T1}")
        page.wait_for_selector("#net-state.online")
        _fill_push(page, "no", "2")
        context.set_offline(True)  # the Wi-Fi drops just before the tap
        page.click("#submit")
        page.wait_for_selector("#send-state:has-text('Not sent yet')")
        assert "queued" in page.locator("#net-state").inner_text()
        assert page.locator("#trial-id").inner_text() == T1  # still the form, values in place
        assert page.locator("#f-steps_taken").input_value() == "2"
        (queued,) = _queue(page)
        assert queued["trial"] == T1 and ["steps_taken", "2"] in queued["fields"]
        assert _count(push_campaign) == 0
        context.set_offline(False)  # back: the queue is sent by itself and the next trial opens
        page.wait_for_selector(f"#flash[data-trial-id='{T1}']", timeout=30_000)
        assert page.locator("#trial-id").inner_text() == T2
        assert _queue(page) == []
        page.wait_for_selector("#net-state.online")
        # the same entry once more, as a replay would send it: answered as the first, stored once
        again = page.evaluate("""async (q) => {
            const body = new FormData(); q.fields.forEach(([k, v]) => body.append(k, v));
            const r = await fetch(q.url, {method: 'POST', body, credentials: 'same-origin'});
            return [r.status, r.redirected, new URL(r.url).search]; }""", queued)
        assert again == [200, True, f"?done={queued['id']}"]
        context.close()
    (only,) = _versions(push_campaign, T1)
    assert (only.version, only.fell, only.steps_taken) == (1, False, 2)
    assert _count(push_campaign) == 1


def test_an_answer_lost_on_the_way_back_is_replayed_and_records_once(browser, push_campaign):
    """The POST reaches the server, the answer never reaches the phone: the replay must not store twice."""
    with live_server(create_app(push_campaign, require_token=False)) as url:
        context = browser.new_context()
        page = context.new_page()
        page.goto(f"{url}/trial/{T1}")
        lost = []

        def drop_answer(route):
            if route.request.method == "POST" and not lost:
                route.fetch()            # the server stores the entry ...
                lost.append(True)
                route.abort("failed")    # ... and the phone sees the network fail
            else:
                route.continue_()

        page.route("**/trial/**", drop_answer)
        _fill_push(page, "yes")  # a fall: the stop rule's not-run records come with it, once
        page.click("#submit")
        page.wait_for_selector(f"#flash[data-trial-id='{T1}']", timeout=30_000)  # the timer's retry
        assert lost == [True]
        assert "Stop rule: 2 trial(s) not run" in page.locator("#stop-notice").inner_text()
        context.close()
    (only,) = _versions(push_campaign, T1)
    assert only.fell is True
    assert _count(push_campaign) == 3  # the fall and the two repeats it leaves not run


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
        _fill_push(page, "no", "1")
    second = app()
    assert second.state.token == token  # the token is the campaign's: the tablet's cookie still works
    with live_server(second, port=port):
        page.click("#submit")
        page.wait_for_selector(f"#flash[data-trial-id='{T1}']", timeout=30_000)
        assert page.locator("#trial-id").inner_text() == T2
        _fill_push(page, "no")
    # submitted while the server is down: queued, then sent when it is back
    page.click("#submit")
    page.wait_for_selector("#send-state:has-text('Not sent yet')")
    with live_server(app(), port=port):
        page.wait_for_selector(f"#flash[data-trial-id='{T2}']", timeout=30_000)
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


def _inside(page, selector: str, width: int, height: int) -> None:
    boxes = [loc.bounding_box() for loc in page.locator(selector).all()]
    assert boxes, f"{selector}: not on the page"
    for box in boxes:
        assert box is not None, f"{selector}: not rendered"
        assert box["y"] >= 0 and box["y"] + box["height"] <= height, f"{selector}: {box} outside 0..{height}"
        assert box["x"] >= 0 and box["x"] + box["width"] <= width, f"{selector}: {box} outside 0..{width}"


def _first_trials(campaign) -> dict[str, str]:
    """The first trial of each test, and the first one whose controller differs from the trial before it."""
    rows = sorted(load_campaign(campaign).schedule, key=lambda t: t.order)
    out: dict[str, str] = {}
    for t in rows:
        out.setdefault(t.test, t.trial_id)
    out["switch"] = next(t.trial_id for p, t in zip(rows, rows[1:]) if p.controller != t.controller)
    return out


#: What must be on the first screen: the settings, the outcome controls of the trial's test, its
#: status choice and the Record button (the push trial's stop rule too).
OUTCOME = {"push": ["#field-fell .choice", "#f-steps_taken", "#stop-rule-here"],
           "rotation": ["#f-actual_rotation_deg", "#f-angle_error_deg", "#f-drift_m"],
           "velocity": ["#f-distance_m", "#f-lateral_offset_m"],
           "switch": ["#controller-switch", "#field-fell .choice"]}


@pytest.mark.parametrize("viewport", list(VIEWPORTS))
def test_the_first_screen_holds_the_next_action(browser, floor_campaign, viewport, tmp_path):
    width, height = VIEWPORTS[viewport]
    trials = _first_trials(floor_campaign)
    with live_server(create_app(floor_campaign, require_token=False)) as url:
        context = browser.new_context(viewport={"width": width, "height": height}, is_mobile=viewport == "phone",
                                      has_touch=viewport != "tablet-landscape")
        page = context.new_page()
        for kind, tid in trials.items():
            page.goto(f"{url}/trial/{tid}")
            page.screenshot(path=str(tmp_path / f"{viewport}-{kind}.png"))
            assert page.evaluate("window.scrollY") == 0
            for selector in ["#trial-id", "#settings dd", *OUTCOME[kind], "#field-status .choice", "#submit"]:
                _inside(page, selector, width, height)
        # a save that follows a fall: the confirmation, the amber stop-rule notice, and still the next action
        page.goto(f"{url}/trial/{T1}")
        _fill_push(page, "yes")
        page.click("#submit")
        page.wait_for_selector(f"#flash[data-trial-id='{T1}']")
        page.screenshot(path=str(tmp_path / f"{viewport}-after-fall.png"))
        assert page.evaluate("window.scrollY") == 0
        for selector in ["#flash", "#stop-notice", "#settings dd", "#field-fell .choice", "#submit"]:
            _inside(page, selector, width, height)
        assert "not run" not in page.locator("#flash").inner_text()
        # a refused save: the summary at the top, the focus on the first bad field, its border red
        page.locator("#f-steps_taken").fill("2.5")
        page.click("#submit")
        page.wait_for_selector("#error-summary")
        _inside(page, "#error-summary", width, height)
        assert "Not saved" in page.locator("#error-summary").inner_text()
        assert "Did it fall?" in page.locator("#error-summary").inner_text()
        assert page.evaluate("document.activeElement.id") == "f-fell-yes"
        _inside(page, "#field-fell .choice", width, height)
        assert page.locator("#f-steps_taken").evaluate("e => getComputedStyle(e).borderTopColor") == "rgb(176, 0, 32)"
        context.close()
    with Store.open(floor_campaign) as st:
        assert [r.trial_id for r in st.iter_current()][0] == T1 and st.latest(T1).fell is True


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
        key = f"sawbench:draft:{campaign_id}|{T1}|v0"
        assert page.evaluate(f"localStorage.getItem('{key}') !== null")
        page.click("#submit")
        page.wait_for_selector(f"#flash[data-trial-id='{T1}']")
        assert page.evaluate(f"localStorage.getItem('{key}')") is None
        page.goto(f"{url}/trial/{T1}")  # now a correction form (version 1): nothing restored over the record
        assert page.locator("#send-state").is_hidden()
        context.close()
    (only,) = _versions(push_campaign, T1)
    assert (only.fell, only.steps_taken, only.notes) == (True, 4, "stumbled, caught by the harness")
