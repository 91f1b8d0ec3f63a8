"""Phone first, measured in a real headless Chromium at 390×844 (a phone), 820×1180 (a tablet) and 1024×768.

On every page: nothing wider than the screen, every touch target at least 44×44 px, every text at
least 14 px (``layout_probe.js`` measures them). On a trial's page the settings, the status and the
Record button are on the first screen, also with a confirmation, a stop-rule notice and a
controller change above them together; trial ids wrap only between their parts; the current
record reads in words and local time. Screenshots go to the test's temporary folder.
"""
from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import quote

import pytest

from sawbench.campaign import load_campaign
from sawbench.records import record_trial
from sawbench.serve import create_app

from .conftest import live_server

pytestmark = pytest.mark.browser

SIZES = {"phone": (390, 844), "tablet": (820, 1180), "landscape": (1024, 768)}
PROBE = (Path(__file__).parent / "layout_probe.js").read_text()
MIN_TARGET_PX, MIN_TEXT_PX = 44, 14


def _check_page(page, width: int, height: int, on_first_screen: list[str], shot: Path) -> dict:
    page.wait_for_selector("body[data-ready='1']")
    page.screenshot(path=str(shot))
    m = page.evaluate(PROBE)
    assert m["scrollWidth"] <= width, f"{shot.name}: the page is {m['scrollWidth']} px wide"
    assert not m["outside"], f"{shot.name}: drawn past the right edge: {m['outside'][:5]}"
    small = [t for t in m["targets"] if t["height"] < MIN_TARGET_PX or t["width"] < MIN_TARGET_PX]
    assert not small, f"{shot.name}: touch targets under {MIN_TARGET_PX} px: {small}"
    tiny = sorted({(t["name"], t["px"]) for t in m["texts"] if t["px"] < MIN_TEXT_PX})
    assert not tiny, f"{shot.name}: text under {MIN_TEXT_PX} px: {tiny}"
    for sel in on_first_screen:
        box = m["boxes"][sel]
        assert box is not None, f"{shot.name}: {sel} is not shown"
        assert box["top"] >= 0 and box["bottom"] <= height and box["right"] <= width, \
            f"{shot.name}: {sel} at {box}, outside the first screen {width}x{height}"
    assert page.evaluate("window.scrollY") == 0
    return m


def _ids_wrap_between_parts(page) -> None:
    """Every part of the id keeps to one line (a part broken inside would have two boxes)."""
    broken = page.evaluate("""() => [...document.querySelectorAll('#trial-id .nw, #flash .nw')]
        .filter(s => s.getClientRects().length > 1).map(s => s.textContent)""")
    assert broken == []


TRIAL_SCREEN = ["#trial-id", "#settings", "#field-status", "#submit"]


@pytest.mark.parametrize("size", list(SIZES))
@pytest.mark.slow
def test_every_page_fits_and_every_target_is_large_enough(browser, floor_campaign, size, tmp_path):
    width, height = SIZES[size]
    c = load_campaign(floor_campaign)
    rows = sorted(c.schedule, key=lambda t: t.order)
    for t in rows[:6]:  # a a a b b b: the next push of b follows
        record_trial(c, t.trial_id, {"fell": "no"})
    with live_server(create_app(floor_campaign, require_token=False)) as url:
        context = browser.new_context(viewport={"width": width, "height": height}, is_mobile=size == "phone",
                                      has_touch=size != "landscape")
        page = context.new_page()
        # the fullest first screen: b falls, its repeats are skipped, and controller a is next
        page.goto(f"{url}/trial/{quote(rows[6].trial_id)}")
        page.locator("#field-fell label:has(input[value=yes])").click()
        page.click("#submit")
        page.wait_for_selector(f"#flash[data-trial-id='{rows[6].trial_id}']")
        assert page.locator("#trial-id").inner_text().replace("\n", "") == rows[9].trial_id
        _check_page(page, width, height, TRIAL_SCREEN + ["#flash", "#undo", "#stop-notice", "#controller-switch",
                                                         "#field-fell"], tmp_path / f"{size}-after-fall.png")
        _ids_wrap_between_parts(page)
        for tid, extra in ((next(t.trial_id for t in rows if t.test == "velocity"), ["#energy-state"]),
                           (next(t.trial_id for t in rows if t.test == "rotation"), [])):
            page.goto(f"{url}/trial/{quote(tid)}")
            _check_page(page, width, height, TRIAL_SCREEN + extra, tmp_path / f"{size}-{tid}.png")
            _ids_wrap_between_parts(page)
            if extra:
                assert page.locator("#energy-text").inner_text() == "Energy: no motor log yet"
        # a recorded trial: the record in words and local time, not the stored values
        page.goto(f"{url}/trial/{quote(rows[7].trial_id)}")
        m = _check_page(page, width, height, ["#trial-id", "#settings"], tmp_path / f"{size}-not-run.png")
        record = dict(zip(page.locator("#current dt").all_inner_texts(), page.locator("#current dd").all_inner_texts()))
        assert record["Status"] == "not run (stop rule)"
        assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d \S+", record["Recorded"]), record["Recorded"]
        for path in ("/", "/trials", f"/trial/{quote(rows[0].trial_id)}/history", "/sheets"):
            page.goto(url + path)
            _check_page(page, width, height, [], tmp_path / f"{size}-{path.strip('/').replace('/', '_') or 'overview'}.png")
        # a refused save: the summary on the first screen, the focus on the first bad field
        page.goto(f"{url}/trial/{quote(rows[9].trial_id)}")
        page.fill("#f-steps_taken", "2.5")
        page.click("#submit")
        page.wait_for_selector("#error-summary")
        _check_page(page, width, height, ["#error-summary", "#field-fell", "#submit"], tmp_path / f"{size}-refused.png")
        assert page.evaluate("document.activeElement.id") == "f-fell-yes"
        assert page.locator("#f-steps_taken").evaluate("e => getComputedStyle(e).borderTopColor") == "rgb(176, 0, 32)"
        context.close()
