"""Printed trial sheets: run order, running headers and footers, pagination, and the page
count Chromium prints.

Expected values come from ``schedule.csv`` read with the csv module (not from the sheet
writer's own objects) and from the page arithmetic worked out by hand.
"""
from __future__ import annotations

import csv
import math
import re

import pytest
from bs4 import BeautifulSoup

from paths import PROTOCOLS
from sawbench.campaign import plan_campaign
from sawbench.campaign.sheets import ROWS_FIRST_PAGE, ROWS_PER_PAGE, RUN_ORDER_SHEET, paginate


def _schedule(folder):
    with open(folder / "schedule.csv", newline="") as fh:
        return sorted(csv.DictReader(fh), key=lambda r: int(r["order"]))


def _soup(path):
    return BeautifulSoup(path.read_text(encoding="utf-8"), "html.parser")


def _ids(soup):
    return [tr["data-trial-id"] for tr in soup.select("table.trials tbody tr")]


def _pages_by_hand(n_rows):
    """Pages of one block of ``n_rows`` trials: the first page, then full pages."""
    return 1 + math.ceil(max(n_rows - ROWS_FIRST_PAGE, 0) / ROWS_PER_PAGE)


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """Push (24 trials per controller), rotation and velocity for controllers a and b."""
    root = tmp_path_factory.mktemp("sheets")
    (root / "push.yaml").write_text(
        'test: push\nname: push\ndirections: ["+x", "-y"]\nforces: [{force_n: 79}, {mass_kg: 12}]\n'
        "durations_ms: [200, 400]\ntrials_per_condition: 3\n")
    (root / "rotation.yaml").write_text("test: rotation\nname: rotation\nomega_rad_s: 0.5\ndurations_s: [5]\n"
                                        "trials: 2\n")
    (root / "velocity.yaml").write_text("test: velocity\nname: velocity\ntrials: 2\n")
    return plan_campaign([root / "push.yaml", root / "rotation.yaml", root / "velocity.yaml"], ["a", "b"],
                         root / "lab-day", seed=3)


def test_the_sheet_files(mixed):
    names = sorted(p.name for p in (mixed.path / "sheets").iterdir())
    assert names == sorted([RUN_ORDER_SHEET] + [f"{t}-{c}.html" for t in ("push", "rotation", "velocity")
                                                for c in ("a", "b")])


def test_one_controller_has_no_run_order_sheet(tmp_path, small_push):
    c = plan_campaign([small_push], ["a"], tmp_path / "one")
    assert [p.name for p in (c.path / "sheets").iterdir()] == ["push-a.html"]


def test_run_order_sheet_lists_the_schedule_in_order(mixed):
    rows = _schedule(mixed.path)
    soup = _soup(mixed.path / "sheets" / RUN_ORDER_SHEET)
    assert _ids(soup) == [r["trial_id"] for r in rows]
    printed = [(td.text for td in tr.select("td")) for tr in soup.select("table.trials tbody tr")]
    # each row: its order number, then its controller
    assert [tuple(list(cells)[:2]) for cells in printed] == [(r["order"], r["controller"]) for r in rows]
    # the controllers really interleave (ABBA): a, b, then b, a for the next condition
    push = [r for r in rows if r["test"] == "push"]
    assert [r["controller"] for r in push[:12]] == ["a"] * 3 + ["b"] * 6 + ["a"] * 3
    # a switch is marked exactly where the controller differs from the previous trial
    switches = [tr["data-trial-id"] for tr in soup.select("table.trials tbody tr.switch")]
    assert switches == [r["trial_id"] for prev, r in zip(rows, rows[1:]) if r["controller"] != prev["controller"]]


def test_per_controller_sheets_follow_the_schedule(mixed):
    rows = _schedule(mixed.path)
    for test in ("push", "rotation", "velocity"):
        for ctrl in ("a", "b"):
            soup = _soup(mixed.path / "sheets" / f"{test}-{ctrl}.html")
            assert _ids(soup) == [r["trial_id"] for r in rows if r["test"] == test and r["controller"] == ctrl]
            assert not soup.select("td.ctrl") and not soup.select("tr.switch")


def test_every_page_names_campaign_test_controller_and_page_n_of_m(mixed):
    rows = {r["trial_id"]: r for r in _schedule(mixed.path)}
    for sheet in (mixed.path / "sheets").iterdir():
        pages = _soup(sheet).select("section.page")
        for n, page in enumerate(pages, start=1):
            page_rows = [rows[tr["data-trial-id"]] for tr in page.select("table.trials tbody tr")]
            assert page_rows, sheet.name
            header = " ".join(page.select_one("header").text.split())
            assert header.endswith(f"page {n} of {len(pages)}"), (sheet.name, header)
            footer = " ".join(page.select_one("footer").text.split())
            assert footer.endswith(f"page {n} of {len(pages)}"), (sheet.name, footer)
            assert page.select_one(".campaign-folder").text == "lab-day"
            assert page.select_one(".campaign-id").text == mixed.campaign_id
            tests = {r["test"] for r in page_rows}
            assert len(tests) == 1 and page.select_one(".test").text == tests.pop()
            assert page.select_one(".controller").text == ", ".join(dict.fromkeys(r["controller"]
                                                                                   for r in page_rows))


def test_footer_names_the_campaign_folder_not_the_staging_one(mixed):
    for sheet in (mixed.path / "sheets").iterdir():
        text = sheet.read_text(encoding="utf-8")
        assert ".lab-day." not in text, sheet.name
        soup = _soup(sheet)
        for footer in soup.select("footer"):
            codes = [c.text for c in footer.select("code")]
            assert codes[:2] == ["sawbench record lab-day", "sawbench serve lab-day"]


def test_a_not_run_box_and_one_line_of_settings_per_trial(mixed):
    soup = _soup(mixed.path / "sheets" / "push-a.html")
    trs = soup.select("table.trials tbody tr")
    assert trs and all(len(tr.select("td.notrun span")) == 1 for tr in trs)
    assert [th.text for th in soup.select("thead")[0].select("th")][-2:] == ["Not run", "Notes"]
    row = soup.select_one('tr[data-trial-id="push-a--y-117.68N-400ms-r1"]')
    # 12 kg hung (117.68 N) for 400 ms: 12 * 9.80665 * 0.4 = 47.07 N·s
    assert [td.text for td in row.select("td.setting")] == ["-y right", "12 kg", "400 ms", "47.1 N·s"]
    assert "first failure" in soup.select_one(".stop-rule").text


def test_the_procedure_is_on_the_first_page_of_each_test(mixed):
    pages = _soup(mixed.path / "sheets" / RUN_ORDER_SHEET).select("section.page")
    starts = [p["data-test"] for p in pages if p.select(".procedure")]
    assert starts == ["push", "rotation", "velocity"]
    assert [p["data-test"] for p in pages if p.select(".stop-rule")] == ["push"]


def test_paginate_by_hand():
    class T:  # the two attributes paginate reads
        def __init__(self, protocol, i):
            self.protocol, self.i = protocol, i
    trials = [T("push", i) for i in range(960)] + [T("rotation", i) for i in range(20)]
    pages = paginate(trials, rows_first=20, rows_per_page=30)
    # push: 20 on the first page, 940 left = 31 full pages of 30 and one of 10; rotation: one page of 20
    assert [len(rows) for _, rows in pages] == [20] + [30] * 31 + [10] + [20]
    assert [first for first, _ in pages] == [True] + [False] * 32 + [True]
    assert [t.i for _, rows in pages[:33] for t in rows] == list(range(960))
    with pytest.raises(ValueError):
        paginate(trials, rows_first=0)


# -- printed by Chromium ---------------------------------------------------------------------

def _pdf_pages(pdf: bytes) -> int:
    """Page count of a PDF, read twice: the page objects, and the page tree's /Count."""
    objects = len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", pdf))
    counts = [int(n) for n in re.findall(rb"/Type\s*/Pages\b[^>]*?/Count\s+(\d+)", pdf)]
    counts += [int(n) for n in re.findall(rb"/Count\s+(\d+)[^>]*?/Type\s*/Pages\b", pdf)]
    assert objects and max(counts) == objects, (objects, counts)
    return objects


def _print(browser, path, fmt):
    page = browser.new_page()
    try:
        page.goto(path.as_uri())
        page.emulate_media(media="print")
        checks = page.evaluate("""() => {
            const mm = px => px / 96 * 25.4;
            const cells = [...document.querySelectorAll('td, th, header, footer')];
            const ids = [...document.querySelectorAll('td.tid div')];
            const line = ids.length ? parseFloat(getComputedStyle(ids[0]).lineHeight) : 0;
            return {
              overflowing: cells.filter(e => e.scrollWidth > e.clientWidth + 1).length,
              widest_table: Math.max(...[...document.querySelectorAll('table.trials')]
                                         .map(t => mm(t.getBoundingClientRect().width))),
              two_line_ids: ids.filter(d => d.getBoundingClientRect().height > 1.5 * line).length,
              tallest_page: Math.max(...[...document.querySelectorAll('section.page')]
                                         .map(s => mm(s.getBoundingClientRect().height))),
            };
        }""")
        return _pdf_pages(page.pdf(format=fmt)), checks
    finally:
        page.close()


@pytest.mark.browser
def test_the_paper_push_campaign_prints_in_at_most_40_a4_pages(browser, tmp_path):
    c = plan_campaign([PROTOCOLS / "push.yaml"], ["a", "b"], tmp_path / "push")
    assert c.n_trials == 960
    sheets = c.path / "sheets"
    expected = {RUN_ORDER_SHEET: _pages_by_hand(960), "push-a.html": _pages_by_hand(480),
                "push-b.html": _pages_by_hand(480)}
    assert expected == {RUN_ORDER_SHEET: 33, "push-a.html": 17, "push-b.html": 17}
    for name, n in expected.items():
        assert len(_soup(sheets / name).select("section.page")) == n
        for fmt in ("A4", "Letter"):
            printed, checks = _print(browser, sheets / name, fmt)
            assert printed == n, (name, fmt, printed)
            assert checks["overflowing"] == 0 and checks["widest_table"] <= 190.5, (name, checks)
            assert checks["two_line_ids"] == 0, (name, checks)  # every trial id on one line
            # US Letter (279.4 mm) less two half-inch margins: fits a browser's default margins too
            assert checks["tallest_page"] <= 254, (name, checks)
    assert expected[RUN_ORDER_SHEET] <= 40 and expected["push-a.html"] + expected["push-b.html"] <= 40


@pytest.mark.browser
def test_long_controller_names_keep_the_page_count(browser, tmp_path):
    c = plan_campaign([PROTOCOLS / "push.yaml", PROTOCOLS / "velocity.yaml"], ["baseline", "quick_v2"],
                      tmp_path / "long")
    n_push = sum(t.test == "push" for t in c.schedule)
    n_walk = c.n_trials - n_push
    expected = _pages_by_hand(n_push) + _pages_by_hand(n_walk)
    for fmt in ("A4", "Letter"):
        printed, checks = _print(browser, c.path / "sheets" / RUN_ORDER_SHEET, fmt)
        assert printed == expected, (fmt, printed, expected)
        assert checks["overflowing"] == 0 and checks["widest_table"] <= 190.5, checks
        assert checks["tallest_page"] <= 254, checks
