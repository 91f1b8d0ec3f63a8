"""report.html printed on A4 in a real headless Chromium: no table runs off the paper."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from sawbench.report import build_report_from_records

pytestmark = pytest.mark.browser

GOLDEN = Path(__file__).resolve().parent / "golden" / "records.csv"
#: A4 less the report's 12 mm margins (``@page`` in report.css), in CSS pixels (96 per inch).
PRINT_WIDTH_PX = (210 - 24) / 25.4 * 96

MEASURE = """() => {
  const page = document.documentElement.clientWidth;
  return Array.from(document.querySelectorAll('table')).map(t => ({
    caption: t.caption ? t.caption.innerText : t.closest('section')?.id,
    right: t.getBoundingClientRect().right, scroll: t.scrollWidth, client: t.clientWidth, page: page,
    columns: t.querySelectorAll('thead th').length}));
}"""


@pytest.fixture(scope="module")
def page(browser):
    pg = browser.new_page(viewport={"width": int(PRINT_WIDTH_PX), "height": 1000})
    yield pg
    pg.close()


@pytest.fixture(scope="module")
def wide_report(tmp_path_factory):
    """The golden records with three more controllers: a comparison table of many rows and 16 columns."""
    import pandas as pd

    golden = pd.read_csv(GOLDEN, dtype={"direction": str, "trial_id": str})
    extra = []
    for k, name in enumerate(["single_contact_pp", "clock_with_long_name", "agility"]):
        copy = golden[golden["controller"] == "a"].copy()
        copy["controller"] = name
        copy["trial_id"] = copy["trial_id"] + f"-{k}"
        extra.append(copy)
    records = pd.concat([golden] + extra, ignore_index=True)
    return build_report_from_records(records, tmp_path_factory.mktemp("print") / "rep", formats=("png",))


def test_every_table_fits_the_a4_width_in_print(page, wide_report):
    page.goto(wide_report.html.as_uri())
    page.emulate_media(media="print")
    tables = page.evaluate(MEASURE)
    assert any(t["columns"] >= 14 for t in tables)  # the wide comparison table is there
    for t in tables:
        assert t["scroll"] <= t["client"] + 1, t
        assert t["right"] <= t["page"] + 1, t
    # the page itself does not scroll sideways either
    assert page.evaluate("document.documentElement.scrollWidth <= document.documentElement.clientWidth + 1")


def test_pdf_on_a4_keeps_the_last_column(page, wide_report, tmp_path):
    page.goto(wide_report.html.as_uri())
    pdf = tmp_path / "report.pdf"
    page.pdf(path=str(pdf), format="A4", print_background=True)
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF")
    # every page is A4: 595 x 842 pt
    boxes = re.findall(rb"/MediaBox\s*\[\s*0\s+0\s+([\d.]+)\s+([\d.]+)\s*\]", data)
    assert boxes and all(abs(float(w) - 595.9) < 1.5 and abs(float(h) - 842.9) < 1.5 for w, h in boxes)
    # with print media the last header of the comparison table is laid out inside the paper
    page.emulate_media(media="print")
    last = page.evaluate("""() => {
      const t = document.querySelector('#comparisons table');
      const ths = t.querySelectorAll('thead th');
      const r = ths[ths.length - 1].getBoundingClientRect();
      return {text: ths[ths.length - 1].innerText, right: r.right, page: document.documentElement.clientWidth};
    }""")
    assert last["text"] == "note" and last["right"] <= last["page"] + 1


def test_figures_print_at_their_own_width_when_they_fit(page, wide_report):
    page.goto(wide_report.html.as_uri())
    page.emulate_media(media="print")
    grids = page.evaluate("""() => Array.from(document.querySelectorAll('figure[id^="fig-push-grid"] img'))
        .map(i => i.getBoundingClientRect().width)""")
    assert grids
    # drawn 7.32 in wide (figures.A4_PRINT_WIDTH_IN): printed at 96 px per inch, not shrunk
    assert all(abs(w - (210 - 24) / 25.4 * 96) < 2 for w in grids)
