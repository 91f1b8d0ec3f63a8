"""Offline first, in a real headless Chromium, with the connection cut by a TCP proxy (not set_offline).

- 20 trials entered with the server unreachable: Next, Back, Reload and the trial list work from
  the pages the service worker keeps; the next trial the device chooses is the one the server's
  own run queue gives for the same entries (a second computation, in Python); after reconnecting
  each entry is recorded exactly once, as the same entries recorded with ``record_trial``;
- an entry the server refuses when it arrives keeps its values on its trial's page ("your unsent
  entry") and in the overview's "Not sent" list, and is re-applied with one tap;
- entries of two tabs are sent by one worker in the order they were made, and a tab that saves
  while earlier entries are still being sent goes on to a trial none of them touches;
- an answer lost on the way back is sent again and still records once;
- a change of the campaign's files gives the device a new copy of the pages, the old one removed.
"""
from __future__ import annotations

import shutil
import threading
from contextlib import contextmanager
from urllib.parse import quote

import pytest

from sawbench.campaign import load_campaign
from sawbench.records import Store, record_trial
from sawbench.serve import create_app
from sawbench.serve.navigation import Scope, run_queue

from .conftest import live_server
from .netproxy import CuttableProxy

pytestmark = pytest.mark.browser

PHONE = {"viewport": {"width": 390, "height": 844}, "is_mobile": True, "has_touch": True}
#: Long enough for a loaded machine; every wait is on an event of the page, never a fixed delay.
WAIT_MS = 60_000


@contextmanager
def serving(campaign):
    """The app under uvicorn, and a proxy in front of it that the browser uses."""
    with live_server(create_app(campaign, require_token=False)) as url:
        proxy = CuttableProxy(("127.0.0.1", int(url.rsplit(":", 1)[1])))
        try:
            yield proxy
        finally:
            proxy.cut()


def _ready(page, offline_copy: bool = True) -> None:
    page.wait_for_selector("body[data-ready='1']", timeout=WAIT_MS)
    if offline_copy:
        page.wait_for_selector("body[data-worker='1']", timeout=WAIT_MS)
        page.wait_for_selector("body[data-offline-ready='1']", timeout=WAIT_MS)


def _open_device(browser, proxy, path="/next"):
    context = browser.new_context(**PHONE)
    page = context.new_page()
    page.goto(proxy.url + path)
    _ready(page, offline_copy=False)
    page.reload()  # now under the service worker, which keeps the campaign
    _ready(page)
    return context, page


def _trial_id(page) -> str:
    return page.locator("#trial-id").inner_text().replace("\n", "")


def _values(tid: str, falls: set[str]) -> dict[str, str]:
    if tid.startswith("push"):
        return {"fell": "yes" if tid in falls else "no"}
    if tid.startswith("rotation"):
        return {"angle_error_deg": "3.5", "drift_m": "0.02"}
    return {"distance_m": "9.62"}


def _enter(page, values: dict[str, str]) -> None:
    for name, value in values.items():
        if name == "fell":
            page.locator(f"#field-fell label:has(input[value={value}])").click()
        else:
            page.fill(f"#f-{name}", value)
    page.click("#submit")


def _waiting(page) -> int:
    return int(page.locator("#net-state").get_attribute("data-waiting") or 0)


def _sent_all(page) -> None:
    """Wait until the device has nothing left to send (the page reports it in its header)."""
    page.wait_for_selector("#net-state[data-waiting='0']", timeout=WAIT_MS)


def _current(campaign):
    with Store.open(campaign) as st:
        return {r.trial_id: r for r in st.iter_current()}, st.count()


@pytest.mark.slow
def test_twenty_trials_offline_with_next_back_reload_then_each_recorded_once(browser, floor_campaign, tmp_path):
    twin = load_campaign(shutil.copytree(floor_campaign, tmp_path / "twin"))  # the same entries, via Python
    rows = sorted(twin.schedule, key=lambda t: t.order)
    falls = {rows[9].trial_id}  # push-a-+x-100N-200ms-r1 falls: the stop rule skips its r2 and r3
    scope = Scope()
    with serving(floor_campaign) as proxy:
        context, page = _open_device(browser, proxy)
        proxy.cut()  # the Wi-Fi is gone for the next twenty trials
        entered = []
        while len(entered) < 20:
            if len(entered) == 14:  # the pushes wait: rotations, then the walks (a scope chosen offline)
                scope = Scope("rotation")
                page.goto(proxy.url + "/next?test=rotation")
            elif len(entered) == 18:
                scope = Scope("velocity")
                page.goto(proxy.url + "/next?test=velocity")
            page.wait_for_selector("body[data-ready='1']", timeout=WAIT_MS)  # the device's state shown, the form its own
            tid = _trial_id(page)
            with Store.open(twin.path) as st:
                expected = run_queue(twin, st.current_states(), scope)[0].trial_id
            assert tid == expected, f"entry {len(entered) + 1}: the device offers {tid}, the run queue {expected}"
            if len(entered) == 3:  # the first trial of controller b after three of a: the warning, offline
                assert page.locator("#controller-switch").is_visible()
                assert "Last recorded from this device: a" in page.locator("#switch-detail").inner_text()
            if len(entered) == 5:
                page.reload()  # a slip of the thumb: the same trial, from the device's copy
                page.wait_for_selector("body[data-ready='1']", timeout=WAIT_MS)
                assert _trial_id(page) == tid and page.locator("body[data-from-cache='1']").count() == 1
            values = _values(tid, falls)
            _enter(page, values)
            page.wait_for_selector(f"#queued-flash:not([hidden]):has-text('{tid}')", timeout=WAIT_MS)
            record_trial(twin, tid, values)
            entered.append(tid)
            if len(entered) == 8:  # Back: the trial just entered, its entry shown waiting to send
                page.go_back()
                page.wait_for_selector("#waiting-entry:not([hidden])", timeout=WAIT_MS)
                assert _trial_id(page) == tid
                page.go_forward()
                page.wait_for_selector("body[data-ready='1']", timeout=WAIT_MS)
        # a printed sheet's page, scanned offline: its first trial still to run on the device
        with Store.open(twin.path) as st:
            left = run_queue(twin, st.current_states(), Scope())
        page.goto(f"{proxy.url}/next?from={rows[8].order}&to={rows[20].order}")
        page.wait_for_selector("body[data-ready='1']", timeout=WAIT_MS)
        assert _trial_id(page) == next(t.trial_id for t in left if rows[8].order <= t.order <= rows[20].order)
        assert _waiting(page) == 20
        page.wait_for_selector("#net-state:text-is('offline · 20')", timeout=WAIT_MS)  # a phone: the count
        assert page.locator("#net-state").get_attribute("title").startswith("20 entries waiting to send")
        # the trial list, filtered on the device: what is still to run of the pushes
        page.goto(proxy.url + "/trials?test=push&status=pending")
        page.wait_for_selector("#matched:has-text('on this device')", timeout=WAIT_MS)
        with Store.open(twin.path) as st:
            pending_push = [t.trial_id for t in run_queue(twin, st.current_states(), Scope("push"))]
        listed = [a.replace("\n", "") for a in page.locator("#trials tbody a").all_inner_texts()]
        assert listed == pending_push
        proxy.restore()  # back in range: the queue goes out by itself
        page.goto(proxy.url + "/")
        _sent_all(page)
        context.close()
    stored, count = _current(floor_campaign)
    expected, expected_count = _current(twin.path)
    assert count == expected_count  # nothing twice
    assert {t: (r.version, r.status, r.notes) for t, r in stored.items()} == \
        {t: (r.version, r.status, r.notes) for t, r in expected.items()}
    for tid in entered:
        assert stored[tid].version == 1
    assert stored[rows[10].trial_id].status == "not_run" and stored[rows[10].trial_id].notes.endswith(f"{rows[9].trial_id} fell")


R1, R2 = "push-a-+x-79N-200ms-r1", "push-a-+x-79N-200ms-r2"


def test_a_refused_queued_entry_keeps_its_values_on_its_trials_page(browser, push_campaign):
    with serving(push_campaign) as proxy:
        context, page = _open_device(browser, proxy, f"/trial/{quote(R1)}")
        proxy.cut()
        _enter(page, {"fell": "yes"})  # r1 falls: its repeats will be not run ...
        page.wait_for_selector("#queued-flash:not([hidden])", timeout=WAIT_MS)
        page.goto(f"{proxy.url}/trial/{quote(R2)}")  # ... but r2 was run and stood (entered from the sheet)
        page.wait_for_selector("#device-note:not([hidden])")
        assert "not run by the stop rule" in page.locator("#device-note").inner_text()
        page.locator("#field-fell label:has(input[value=no])").click()
        page.fill("#f-steps_taken", "7")
        page.locator("#more-entry summary").click()
        page.fill("#f-notes", "rope slack")
        page.click("#submit")
        page.wait_for_selector("#queued-flash:not([hidden])", timeout=WAIT_MS)
        proxy.restore()
        page.goto(proxy.url + "/")
        page.wait_for_selector("#net-state[data-waiting='0'][data-refused='1']", timeout=WAIT_MS)
        not_sent = page.locator("#not-sent")
        assert not_sent.is_visible() and R2 in not_sent.inner_text() and "recorded meanwhile" in not_sent.inner_text()
        page.locator(f"#not-sent a:has-text('{R2}')").click()
        box = page.locator("#unsent-entry")
        box.wait_for()
        text = box.inner_text()
        assert "Your unsent entry" in text and "Steps taken\n7" in text and "rope slack" in text
        page.click("#reapply")  # one tap: the values back in the form (a correction of the not-run record)
        assert page.locator("#field-fell input[value=no]").is_checked()
        assert page.locator("#f-steps_taken").input_value() == "7"
        assert page.locator("#f-reason").input_value().startswith("entered on a device at")
        page.click("#submit")
        page.wait_for_selector(f"#flash[data-trial-id='{R2}']", timeout=WAIT_MS)
        page.goto(proxy.url + "/")
        page.wait_for_selector("#net-state[data-refused='0']", timeout=WAIT_MS)
        assert not page.locator("#not-sent").is_visible()
        context.close()
    with Store.open(push_campaign) as st:
        r2 = st.history(R2)
    assert [(r.version, r.status) for r in r2] == [(1, "not_run"), (2, "done")]
    assert (r2[1].steps_taken, r2[1].notes, r2[1].fell) == (7, "rope slack", False)


def test_two_tabs_are_sent_in_order_by_one_worker(browser, push_campaign, monkeypatch):
    import sawbench.serve.entry as entry
    hold, holding = threading.Event(), threading.Event()
    real = entry.record_trial

    def slow_first(*args, **kwargs):  # the server takes its time over the first entry
        if not holding.is_set():
            holding.set()
            assert hold.wait(WAIT_MS / 1000)
        return real(*args, **kwargs)

    monkeypatch.setattr(entry, "record_trial", slow_first)
    r3 = "push-a-+x-79N-200ms-r3"
    with serving(push_campaign) as proxy:
        context, a = _open_device(browser, proxy, f"/trial/{quote(R1)}")
        b = context.new_page()
        b.goto(f"{proxy.url}/trial/{quote(r3)}")
        _ready(b)
        proxy.cut()
        _enter(a, {"fell": "no"})
        a.wait_for_selector(f"#queued-flash:not([hidden]):has-text('{R1}')", timeout=WAIT_MS)
        assert _trial_id(a) == R2
        _enter(a, {"fell": "no"})
        a.wait_for_selector(f"#queued-flash:not([hidden]):has-text('{R2}')", timeout=WAIT_MS)
        proxy.restore()
        a.evaluate("navigator.serviceWorker.controller.postMessage({type: 'flush', campaign: document.body.dataset.campaign})")
        assert holding.wait(WAIT_MS / 1000)  # the worker is sending r1 (the server holds it)
        _enter(b, {"fell": "no"})  # the other tab saves meanwhile: its entry waits behind
        b.wait_for_selector(f"#queued-flash:not([hidden]):has-text('{r3}')", timeout=WAIT_MS)
        # not r1 or r2 (still being sent) as the server would say now, but the trial after all three
        assert _trial_id(b) == "push-a-+x-100N-200ms-r1"
        hold.set()
        for p in (a, b):
            p.reload()
            _sent_all(p)
            assert p.locator("#live-conflict").is_hidden()  # its own entries are not "recorded elsewhere"
        context.close()
    with Store.open(push_campaign) as st:
        rows = st._conn.execute("SELECT trial_id, version FROM records ORDER BY seq").fetchall()
    assert rows == [(R1, 1), (R2, 1), (r3, 1)]  # once each, in the order they were made


def test_an_answer_lost_on_the_way_back_is_sent_again_and_records_once(browser, push_campaign):
    with serving(push_campaign) as proxy:
        context, page = _open_device(browser, proxy, f"/trial/{quote(R1)}")
        proxy.drop_post_answers()  # the server stores the entry, the phone sees the network fail
        _enter(page, {"fell": "yes"})
        page.wait_for_selector("#queued-flash:not([hidden])", timeout=WAIT_MS)
        assert proxy.wait_dropped(WAIT_MS / 1000)  # sent, and its answer lost on the way back
        page.wait_for_selector("#net-state[data-waiting='1']", timeout=WAIT_MS)
        proxy.drop_post_answers(False)
        _sent_all(page)  # sent again by the worker: answered as the first time
        context.close()
    stored, count = _current(push_campaign)
    assert stored[R1].fell is True and stored[R1].version == 1
    assert count == 3  # the fall and the two repeats it leaves not run, once


def test_a_changed_campaign_gives_the_device_a_new_copy(browser, push_campaign):
    with serving(push_campaign) as proxy:
        context, page = _open_device(browser, proxy, "/")
        before = page.evaluate("caches.keys()")
        (path,) = [k for k in before if k.startswith("sawbench-pages-")]
        with open(push_campaign / "campaign.yaml", "a") as fh:
            fh.write("\n")  # the campaign's files changed (bytes only: the app keeps serving)
        page.reload()
        _ready(page)  # the worker told the page it keeps the campaign: the new copy is complete
        after = [k for k in page.evaluate("caches.keys()") if k.startswith("sawbench-pages-")]
        assert len(after) == 1 and after != [path]
        context.close()
