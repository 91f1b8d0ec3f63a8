"""Printed trial sheets: run order, running headers and footers, boxes from the field registry,
pagination, and what Chromium prints (a small campaign here; the paper's 960-trial push campaign
is printed by benchmarks/bench_sheets.py).

Expected values come from ``schedule.csv`` read with the csv module (not from the sheet
writer's own objects), from the field registry, and from the page arithmetic worked out by hand.
"""
from __future__ import annotations

import csv
import re
import subprocess

import pytest
from bs4 import BeautifulSoup

from sawbench.campaign import plan_campaign
from sawbench.campaign import sheet_pages as sp
from sawbench.campaign.sheets import RUN_ORDER_SHEET
from sawbench.errors import ValidationError
from sawbench.trials.fields import sheet_fields


def _schedule(folder):
    with open(folder / "schedule.csv", newline="") as fh:
        return sorted(csv.DictReader(fh), key=lambda r: int(r["order"]))


def _soup(path):
    return BeautifulSoup(path.read_text(encoding="utf-8"), "html.parser")


def _ids(soup):
    return [tr["data-trial-id"] for tr in soup.select("table.trials tbody tr")]


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """Push (24 trials per controller), rotation and velocity (measuring energy) for controllers a and b."""
    root = tmp_path_factory.mktemp("sheets")
    (root / "push.yaml").write_text(
        'test: push\nname: push\ndirections: ["+x", "-y"]\nforces: [{force_n: 79}, {mass_kg: 12}]\n'
        "durations_ms: [200, 400]\ntrials_per_condition: 3\n")
    (root / "rotation.yaml").write_text("test: rotation\nname: rotation\nomega_rad_s: 0.5\ndurations_s: [5]\n"
                                        "trials: 2\n")
    (root / "velocity.yaml").write_text("test: velocity\nname: velocity\ntrials: 2\n")
    (root / "energy.yaml").write_text("schema_version: 2\ntest: energy\nname: energy\ntrials: 2\n"
                                      "share_velocity_walk: true\n")
    return plan_campaign([root / f"{n}.yaml" for n in ("push", "rotation", "velocity", "energy")], ["a", "b"],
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
    printed = [[td.get_text() for td in tr.select("td")] for tr in soup.select("table.trials tbody tr")]
    assert [tuple(cells[:2]) for cells in printed] == [(r["order"], r["controller"]) for r in rows]
    # the id in two lines: test and controller, then the condition and repeat
    assert [cells[2] for cells in printed] == [r["trial_id"] for r in rows]
    push = [r for r in rows if r["test"] == "push"]
    assert [r["controller"] for r in push[:12]] == ["a"] * 3 + ["b"] * 6 + ["a"] * 3  # ABBA
    switches = [tr["data-trial-id"] for tr in soup.select("table.trials tbody tr.switch")]
    assert switches == [r["trial_id"] for prev, r in zip(rows, rows[1:]) if r["controller"] != prev["controller"]]


def test_per_controller_sheets_follow_the_schedule(mixed):
    rows = _schedule(mixed.path)
    for test in ("push", "rotation", "velocity"):
        for ctrl in ("a", "b"):
            soup = _soup(mixed.path / "sheets" / f"{test}-{ctrl}.html")
            assert _ids(soup) == [r["trial_id"] for r in rows if r["test"] == test and r["controller"] == ctrl]
            assert not soup.select("td.ctrl") and not soup.select("tr.switch")


def test_every_page_names_campaign_tests_controllers_and_page_n_of_m(mixed):
    rows = {r["trial_id"]: r for r in _schedule(mixed.path)}
    for sheet in (mixed.path / "sheets").iterdir():
        pages = _soup(sheet).select("section.page")
        for n, page in enumerate(pages, start=1):
            page_rows = [rows[tr["data-trial-id"]] for tr in page.select("table.trials tbody tr")]
            assert page_rows, sheet.name
            assert " ".join(page.select_one("header h1").text.split()).endswith(f"page {n} of {len(pages)}")
            assert " ".join(page.select_one("footer").text.split()).endswith(f"page {n} of {len(pages)}")
            assert page.select_one(".campaign-folder").text == "lab-day"
            assert page.select_one(".campaign-id").text == mixed.campaign_id
            assert page.select_one(".test").text == ", ".join(dict.fromkeys(r["test"] for r in page_rows))
            assert page.select_one(".controller").text == ", ".join(dict.fromkeys(r["controller"] for r in page_rows))
            assert (page["data-first-order"], page["data-last-order"]) == (page_rows[0]["order"], page_rows[-1]["order"])


def test_the_boxes_are_the_field_registrys(mixed):
    for test, sheet in (("push", "push-a.html"), ("rotation", "rotation-a.html"), ("velocity", "velocity-a.html")):
        heads = [th.text for th in _soup(mixed.path / "sheets" / sheet).select("table.trials thead")[0].select("th")]
        boxes = [f.sheet for f in sheet_fields(test)]
        start = heads.index(boxes[0])
        assert heads[start:start + len(boxes)] == boxes, (test, heads)  # the registry's, in its order
        assert heads[-1] == "Notes"
        # a motor log file where energy is measured; a Not run tick where a stop rule skips trials
        assert ("Motor log file" in heads) == (test == "velocity")
        assert ("Not run" in heads) == (test == "push")
    row = _soup(mixed.path / "sheets" / "push-a.html").select_one('tr[data-trial-id="push-a--y-117.68N-400ms-r1"]')
    # 12 kg hung (117.68 N) for 400 ms: 12 * 9.80665 * 0.4 = 47.07 N·s
    assert [td.text for td in row.select("td.setting")] == ["-y right", "12 kg", "400 ms", "47.1 N·s"]
    assert len(row.select("td.yn span")) == 2 and len(row.select("td.notrun span")) == 1


def test_a_sheet_that_would_not_fit_is_refused_naming_its_columns(monkeypatch):
    from sawbench.trials.fields import OutcomeField
    extra = [OutcomeField(f"x{i}", "velocity", "number", f"X{i}", "m", "", None, False, True, None, None, None,
                          sheet=f"Extra {i} (m)") for i in range(3)]
    monkeypatch.setattr(sp, "sheet_fields", lambda test: tuple(sheet_fields(test)) + tuple(extra))
    with pytest.raises(ValidationError, match=r"velocity trial sheet would be \d+ mm wide.*Extra 0 \(m\) 20 mm"):
        sp.columns("velocity", energy=True, stop_rule=False, run_order=True)


def test_the_widest_sheet_fits_the_paper():
    for test in ("push", "rotation", "velocity"):
        cols = sp.columns(test, energy=test == "velocity", stop_rule=test == "push", run_order=True)
        assert sum(c.width_mm for c in cols) == pytest.approx(sp.PAGE_WIDTH_MM)
        assert all(c.width_mm >= sp.BOX_MM for c in cols if c.kind in ("box", "yesno", "log", "notes"))
        assert sp.ROW_MM >= 8.0


class _T:  # what pack reads of a trial
    def __init__(self, protocol, i):
        self.protocol, self.test, self.i = protocol, protocol, i


def test_pack_by_hand():
    body = sp.BODY_MM  # 254 - 22 - 7 = 225 mm
    heading = 40.0
    first_rows = int((body - heading - sp.TABLE_HEAD_MM) // sp.ROW_MM)        # (225 - 40 - 11) / 8.2 = 21
    next_rows = int((body - sp.CONTINUED_MM - sp.TABLE_HEAD_MM) // sp.ROW_MM)  # (225 - 6 - 11) / 8.2 = 25
    assert (first_rows, next_rows) == (21, 25)
    trials = [_T("push", i) for i in range(100)] + [_T("rotation", i) for i in range(10)]
    pages = sp.pack(trials, {"push": heading, "rotation": heading})
    # push: 21 + 25 + 25 + 25 = 96 on four pages, its last 4 rows then rotation's heading and 10 rows on the fifth
    assert [[len(b.trials) for b in p.blocks] for p in pages] == [[21], [25], [25], [25], [4, 10]]
    assert [[b.first for b in p.blocks] for p in pages] == [[True], [False], [False], [False], [False, True]]
    assert [t.i for p in pages for b in p.blocks for t in b.trials if t.protocol == "push"] == list(range(100))
    # a last page that would hold 2 rows takes rows from the page before, until a third full
    pages = sp.pack([_T("push", i) for i in range(48)], {"push": heading})
    assert [len(p.blocks[0].trials) for p in pages] == [21, 19, 8]
    assert pages[-1].height_mm() >= body / 3 and pages[-2].height_mm() >= body / 3


# -- printed by Chromium ---------------------------------------------------------------------

MEASURE = """() => {
  const mm = px => px / 96 * 25.4;
  const pages = [...document.querySelectorAll('section.page')];
  const body = p => { const h = p.querySelector('header').getBoundingClientRect(), f = p.querySelector('footer').getBoundingClientRect();
                      return [h.bottom, f.top]; };
  return {
    overflowing_pages: pages.filter(p => p.scrollHeight > p.clientHeight + 1).length,
    clipped: [...document.querySelectorAll('td, th, .id-head, .id-tail, td.ctrl div')]
      .filter(e => e.scrollWidth > e.clientWidth + 1).map(e => e.textContent.trim()).slice(0, 5),
    widest_table: Math.max(...[...document.querySelectorAll('table.trials')].map(t => mm(t.getBoundingClientRect().width))),
    tallest_page: Math.max(...pages.map(s => mm(s.getBoundingClientRect().height))),
    smallest_box: Math.min(...[...document.querySelectorAll('td.box')].map(td => mm(td.getBoundingClientRect().width))),
    lowest_row: Math.min(...[...document.querySelectorAll('table.trials tbody tr')].map(tr => mm(tr.getBoundingClientRect().height))),
    fill: pages.map(p => { const [top, bottom] = body(p); const last = [...p.querySelectorAll('.block')].pop();
                           return (last.getBoundingClientRect().bottom - top) / (bottom - top); }),
  };
}"""


def _printed_pages(pdf: bytes, tmp_path) -> int:
    """Page count of a PDF by pdfinfo (poppler), or by its page objects where poppler is missing."""
    path = tmp_path / "sheet.pdf"
    path.write_bytes(pdf)
    try:
        out = subprocess.run(["pdfinfo", str(path)], capture_output=True, text=True, check=True).stdout
        return int(re.search(r"^Pages:\s+(\d+)", out, re.M).group(1))
    except (OSError, subprocess.CalledProcessError):
        return len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", pdf))


@pytest.mark.browser
@pytest.mark.slow
def test_chromium_prints_the_stated_pages_with_nothing_cut_off(browser, mixed, tmp_path):
    for sheet in sorted((mixed.path / "sheets").iterdir()):
        stated = len(_soup(sheet).select("section.page"))
        page = browser.new_page()
        try:
            page.goto(sheet.as_uri())
            page.emulate_media(media="print")
            m = page.evaluate(MEASURE)
            for fmt in ("A4", "Letter"):
                assert _printed_pages(page.pdf(format=fmt), tmp_path) == stated, (sheet.name, fmt)
        finally:
            page.close()
        assert m["overflowing_pages"] == 0 and m["clipped"] == [], (sheet.name, m)
        assert m["widest_table"] <= 190.5 and m["tallest_page"] <= 254.5, (sheet.name, m)
        assert m["smallest_box"] >= 19.9 and m["lowest_row"] >= 8.0, (sheet.name, m)  # writing boxes 20 x 8 mm
        if stated > 1:  # no page two-thirds empty
            assert min(m["fill"]) >= 1 / 3, (sheet.name, m["fill"])
