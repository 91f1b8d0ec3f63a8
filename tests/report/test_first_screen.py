"""The first screen of report.html answers the question: the decisive findings first.

- the headline (:func:`sawbench.report.render.verdict_text.headline`) lists the rows with a
  better side, smallest Holm p first, then one line for the rest;
- a push comparison whose intervals are all unbounded says so in one short sentence;
- in a real headless Chromium at 390 x 844 the first finding is on screen without
  scrolling and the page never scrolls sideways (390, 768 and 1024 px);
- trade-off panels keep long controller names whole.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from sawbench.report import build_report_from_records, compute_metrics
from sawbench.report.render.figures import controller_colours
from sawbench.report.verdict.reasons import join_side_notes
from sawbench.report.render.tradeoff import panel_data, panel_figure
from sawbench.report.verdict.rows import verdict_rows
from sawbench.report.render.verdict_text import display_rows, headline, statement_head

from .synth import _frame, campaign, push_records, rotation_records, walk_records
from .verdict_fixture import CLOCK, ROWS, SINGLE

UNBOUNDED = "{}: {} interval unbounded (Fieller: slope not clearly below zero)"
LONG = "clock_with_a_rather_long_name"


# -- the reason of a push comparison -----------------------------------------------------------


def _shallow_push(controllers=("base", "quick"), counts=(2, 2, 1, 1), n=2,
                  impulses=(10.0, 20.0, 30.0, 40.0)) -> pd.DataFrame:
    """Two controllers with the same shallow survival curve: k of n survive at each impulse (+x)."""
    rows = []
    for ctrl in controllers:
        for j, k in zip(impulses, counts):
            for r in range(n):
                rows.append(dict(campaign_id="c", trial_id=f"push-{ctrl}-{j:g}-r{r}", test="push", controller=ctrl,
                                 source="sim", direction="+x", force_n=j * 10, duration_ms=100.0, impulse_ns=j,
                                 status="done", fell=r >= k))
    return _frame(rows)


def test_a_shallow_pair_is_one_short_sentence_without_a_made_up_ratio():
    records = _shallow_push()
    row = next(r for r in verdict_rows(records) if r["metric"] == "push_impulse_tolerance")
    # the same outcomes on both sides, condition by condition
    assert row["claim"] == "identical" and row["better"] is None
    assert row["statement"].startswith("identical outcomes in forward (+x) impulse tolerance")
    assert len(row["statement"]) < 140


def test_side_notes_are_condensed_but_nothing_is_lost():
    a = "; ".join([UNBOUNDED.format("hardware", "J50"), "hardware: fitted J90 is below zero impulse (-20.1 N·s): "
                   "not given", "hardware: J50 extrapolated beyond the tested impulses (15.8-42.8 N·s)"])
    b = "; ".join([UNBOUNDED.format("sim", "J50"), UNBOUNDED.format("sim", "J90")])
    assert join_side_notes(a, b, sides=("hardware", "sim")) == (
        "J50 Fieller interval unbounded for hardware (slope not clearly below zero); "
        "J50 and J90 Fieller intervals unbounded for sim (slope not clearly below zero); "
        "hardware: fitted J90 is below zero impulse (-20.1 N·s): not given; "
        "hardware: J50 extrapolated beyond the tested impulses (15.8-42.8 N·s)")
    # the same note on both sides is said once, naming both; a note without a side stays as it is
    clipped = "{}: J90 interval lower bound clipped to 0 N·s"
    assert join_side_notes(clipped.format("a"), clipped.format("b") + "; b did not fall at any tested impulse",
                           sides=("a", "b")) == ("a and b: J90 interval lower bound clipped to 0 N·s; "
                                                 "b did not fall at any tested impulse")
    assert join_side_notes("", None) is None


# -- the headline ------------------------------------------------------------------------------


def test_headline_lists_the_findings_strongest_evidence_first():
    h = headline(ROWS)
    # two rows are findings: +y (Holm p 4e-5) before +x (Holm p 0.012)
    assert [f["head"] for f in h["findings"]] == [
        "single_contact withstands 1.82x the sideways (+y) impulse of clock",
        "single_contact withstands at least 1.10x the forward (+x) impulse of clock"]
    assert h["findings"][0]["detail"] == "J50 62.0 vs 34.0 N·s; 98.8 % CI 1.60-2.00x; Holm p < 0.001"
    assert h["findings"][1]["detail"].startswith("J50 more than 107 vs 40.0 N·s; one-sided")
    assert h["findings"][0]["n"] == "n = 20 vs 20"
    assert h["no_difference"].startswith("No detectable difference in 1 comparison")
    assert h["no_difference"].endswith("velocity |error|.")
    assert h["untold"].endswith("rotation drift 5 s.")
    # each finding links to its row in the table (metric order: +y is row 0, +x row 1)
    anchors = {r["group"]: r["anchor"] for r in display_rows(ROWS)}
    assert [f["anchor"] for f in h["findings"]] == [anchors["+y"], anchors["+x"]]
    # weaker evidence moves a row down, whatever its place in the table
    swapped = [dict(ROWS[0], p_value_holm=0.03), dict(ROWS[1], p_value_holm=0.001)] + ROWS[2:]
    assert [f["anchor"] for f in headline(swapped)["findings"]] == [anchors["+x"], anchors["+y"]]


def test_suggestive_rows_are_listed_apart_and_never_as_findings():
    suggestive = dict(ROWS[2], claim="suggestive", p_value=0.01, p_value_holm=0.2,
                      statement="suggestive only, not a finding: single_contact tracks the commanded speed more "
                                "closely than clock (mean |error| 0.02 vs 0.03 m/s; p = 0.01, but Holm p = 0.2)")
    h = headline([suggestive])
    assert h["findings"] == [] and len(h["suggestive"]) == 1
    assert h["suggestive"][0]["head"] == "single_contact tracks the commanded speed more closely than clock"


def test_statement_head_keeps_side_labels_in_parentheses():
    assert statement_head("clock (hardware) walks closer to the 1 m/s command than clock (sim) "
                          "(1.00 vs 0.958 m/s; 0.042 m/s closer, 0.023 to 0.061, Welch p < 0.001)") == \
        "clock (hardware) walks closer to the 1 m/s command than clock (sim)"
    assert statement_head("a has lower drift (5 s) than b (0.026 vs 0.048 m, Welch p = 0.0031)") == \
        "a has lower drift (5 s) than b"
    assert statement_head("no parenthesis") == "no parenthesis"


def test_headline_names_the_source_when_the_verdict_holds_several():
    rows = [dict(ROWS[0]), dict(ROWS[0], a="single_contact (hardware)", b="clock (hardware)",
                                better="single_contact (hardware)", p_value_holm=0.004)]
    assert [f["where"] for f in headline(rows)["findings"]] == ["sim", "hardware"]
    assert headline(ROWS)["findings"][0]["where"] == ""  # one source: no tag


# -- in a real browser ---------------------------------------------------------------------------


def _synthetic_campaign() -> pd.DataFrame:
    """base walks on the command and cheaper; the long-named controller walks slower, costs more.

    Pushes: the same curve for both (+y), and in +x one too shallow for bounded intervals.
    """
    rng = np.random.default_rng(12)
    ctrls = {"base": 1.0, LONG: 0.93}
    return campaign(
        push_records(rng, {"base": 45.0, LONG: 45.0}, directions=("+y",)), _shallow_push(("base", LONG)),
        rotation_records(rng, {"base": (2.0, 0.05), LONG: (2.0, 0.05)}),
        walk_records(rng, ctrls, work_j_per_m={"base": 170.0, LONG: 195.0}, trials=6))


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    return build_report_from_records(_synthetic_campaign(), tmp_path_factory.mktemp("first-screen") / "rep",
                                     formats=("png",))


def _strongest(rows: list[dict]) -> dict:
    """The finding with the smallest Holm p (then raw p), picked from summary.json by hand."""
    decisive = [r for r in rows if r["claim"] == "finding"]
    return min(decisive, key=lambda r: (r["p_value_holm"], r["p_value"]))


@pytest.mark.browser
def test_first_finding_is_on_the_phone_screen_and_nothing_scrolls_sideways(browser, report):
    rows = json.loads(report.summary.read_text())["verdict"]
    strongest = _strongest(rows)
    assert strongest["metric"] in ("velocity_abs_error_m_s", "cost_of_transport")  # the known effects
    page = browser.new_page(viewport={"width": 390, "height": 844})
    page.goto(report.html.as_uri())
    first = page.evaluate("""() => {
      const li = document.querySelector('#headline ol.findings li');
      const r = li.getBoundingClientRect();
      return {head: li.querySelector('.head').innerText, top: r.top, bottom: r.bottom, scrollY: window.scrollY,
              height: window.innerHeight, width: document.documentElement.scrollWidth};
    }""")
    assert first["scrollY"] == 0 and 0 <= first["top"] and first["bottom"] <= first["height"], first
    # the statement of that row up to its parenthesis of numbers (controller pairs: plain names)
    assert first["head"] == strongest["statement"].split(" (")[0]
    assert first["width"] <= 390
    # the wide tables scroll inside their own box, at tablet widths too
    for width, height in ((768, 1024), (1024, 768)):
        page.set_viewport_size({"width": width, "height": height})
        assert page.evaluate("document.documentElement.scrollWidth") <= width
    assert page.evaluate("""() => Array.from(document.querySelectorAll('section:not(#verdict) table'))
        .every(t => ['table-scroll', 'table-fit'].some(c => t.parentElement.classList.contains(c)))""")
    page.close()


@pytest.mark.browser
def test_a_reason_is_one_line_until_opened(browser, report):
    page = browser.new_page(viewport={"width": 390, "height": 844})
    page.goto(report.html.as_uri())
    sizes = page.evaluate("""() => {
      const d = Array.from(document.querySelectorAll('#verdict details.reason'))
        .sort((x, y) => y.innerText.length - x.innerText.length)[0];
      const s = d.querySelector('summary');
      const line = parseFloat(getComputedStyle(s).lineHeight);
      const closed = s.getBoundingClientRect().height;
      d.open = true;
      return {line: line, closed: closed, open: s.getBoundingClientRect().height, text: s.innerText};
    }""")
    assert len(sizes["text"]) > 60, sizes  # a reason too long for one line at 390 px
    assert sizes["closed"] <= 1.5 * sizes["line"] < sizes["open"], sizes
    page.close()


# -- trade-off panels ------------------------------------------------------------------------------


def test_long_controller_names_are_not_cut_in_trade_off_panels():
    records = _synthetic_campaign()
    metrics = compute_metrics(records)
    points = panel_data(metrics, records)
    colours = controller_colours(records["controller"].unique())
    for names, place in (({}, "below"), ({(LONG, "sim"): "lc (sim)"}, "beside")):
        fig = panel_figure(points, "velocity_abs_error_m_s", colours, names)
        fig.canvas.draw()
        legend = (fig.legends or [fig.axes[0].get_legend()])[0]
        texts = [t.get_text() for t in legend.get_texts()]
        assert texts == ["base (sim)", names.get((LONG, "sim"), f"{LONG} (sim)")]
        box, axes = legend.get_window_extent(), fig.axes[0].get_window_extent()
        assert fig.bbox.x0 - 1 <= box.x0 and box.x1 <= fig.bbox.x1 + 1 and box.y0 >= fig.bbox.y0 - 1
        for t in legend.get_texts():  # every label ends inside the figure
            assert t.get_window_extent().x1 <= fig.bbox.x1 + 1, t.get_text()
        if place == "below":
            assert box.y1 <= axes.y0
        else:
            assert box.x0 >= axes.x1
        plt.close(fig)
