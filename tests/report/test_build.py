"""The whole report on the golden campaign: files, summary.json contract, HTML sections."""
import json
import math
from datetime import datetime, timezone

import pytest
from bs4 import BeautifulSoup

from sawbench.report import build_report_from_records
from sawbench.report.summary import CONTRACT_FIELDS, SCHEMA_VERSION

from .conftest import load_golden, report_soup


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return build_report_from_records(load_golden(), out, generated_at=datetime(2025, 4, 1, tzinfo=timezone.utc))


@pytest.fixture(scope="module")
def doc(result):
    return json.loads(result.summary.read_text())


@pytest.fixture(scope="module")
def soup(result):
    return report_soup(result.html.read_text())


def test_files_written(result):
    out = result.out_dir
    assert (out / "report.html").is_file() and (out / "summary.json").is_file()
    for name in ("push", "impulse_tolerance", "rotation", "velocity", "energy", "comparisons", "sim_vs_hardware",
                 "warnings"):
        assert (out / "tables" / f"{name}.csv").is_file()
    names = {p.name for p in result.figures}
    for stem in ("push-grid-a-hardware", "push-grid-b-hardware", "push-success-impulse", "rotation", "walk"):
        assert f"{stem}.png" in names
    assert not any(n.endswith(".svg") for n in names)        # SVG only on request
    assert not list((out / "figures").glob("*.svg"))
    assert all(p.stat().st_size > 1000 for p in result.figures)


def test_summary_contract_fields_and_version(doc):
    assert doc["schema"] == "sawbench.summary" and doc["schema_version"] == SCHEMA_VERSION
    for table, fields in CONTRACT_FIELDS.items():
        assert doc[table], table
        for row in doc[table]:
            assert list(row)[: len(fields)] == fields, table
    assert doc["methods"]["std"].startswith("sample standard deviation (ddof=1)")


def test_summary_numbers_match_hand_computation(doc):
    push = {(r["controller"], r["direction"], r["force_n"], r["duration_ms"]): r for r in doc["push"]}
    r = push[("a", "+x", 150.0, 200.0)]
    assert (r["trials"], r["successes"], r["not_run"]) == (3, 2, 2)
    assert r["success_rate"] == pytest.approx(2 / 3)
    rot = {(r["controller"], r["duration_s"]): r for r in doc["rotation"]}
    assert rot[("a", 5.0)]["angle_error_deg_std"] is None  # one trial: std is null, not 0
    assert rot[("a", 1.0)]["angle_error_deg_mean_abs"] == pytest.approx(3.0)
    vel = {(r["controller"], r["source"]): r for r in doc["velocity"]}
    assert vel[("a", "hardware")]["velocity_m_s_mean"] == pytest.approx(1.13)
    assert vel[("a", "sim")]["velocity_m_s_mean"] == pytest.approx(0.97)
    tol = [t for t in doc["impulse_tolerance"] if t["controller"] == "a" and t["direction"] == "+x"]
    pooled = next(t for t in tol if t["duration_ms"] is None)
    assert pooled["status"] == "ok" and pooled["method"].startswith("logistic regression")
    assert all(c["test"] and "p_value" in c for c in doc["comparisons"])
    flagged = [g for g in doc["sim_vs_hardware"] if g["metric"] == "velocity_abs_error_m_s"]
    assert flagged and flagged[0]["flagged"] is True and flagged[0]["hardware"] == pytest.approx(0.13)


def test_summary_is_strict_json(result):
    text = result.summary.read_text()
    assert "NaN" not in text and "Infinity" not in text


SECTIONS = ["header", "warnings", "push", "impulse-tolerance", "rotation", "velocity", "energy", "comparisons",
            "sim-vs-hardware", "methods"]


def test_html_has_every_section_and_is_self_contained(soup):
    for sid in SECTIONS:
        assert soup.find(id=sid) is not None, sid
    assert not soup.find_all("script")
    assert not soup.find_all("link")
    for img in soup.find_all("img"):
        assert img["src"].startswith("data:image/png;base64,")
    assert "@media print" in soup.find("style").text
    # Nothing is fetched from elsewhere: no http(s) or file references in src/href.
    for tag in soup.find_all(src=True) + soup.find_all(href=True):
        ref = tag.get("src") or tag.get("href")
        assert ref.startswith(("data:", "#")), ref


def test_html_header_lists_protocols_controllers_sources_and_counts(soup):
    header = soup.find(id="header")
    # the campaign hashes sit below the verdict, in their own section
    text = header.get_text(" ", strip=True) + " " + soup.find(id="campaigns").get_text(" ", strip=True)
    for needle in ("push aaaa1111", "rotation bbbb2222", "velocity cccc3333", "sawbench 0.", "hardware, sim",
                   "47 planned trials", "2025-03-01"):
        assert needle in text, needle
    assert [s.get_text() for s in header.select(".controller")] == ["a", "b"]
    assert len(header.select(".swatch")) == 2


def test_html_sections_hold_their_figures_and_tables(soup):
    push = soup.find(id="push")
    assert len(push.find_all("img")) == 3  # two grids and success against impulse
    rows = push.find("table").find_all("tr")
    assert len(rows) == 1 + 7
    assert soup.find(id="rotation").find("img") is not None
    assert soup.find(id="velocity").find("img") is not None
    assert "0.13" in soup.find(id="sim-vs-hardware").get_text()
    assert "Fisher" in soup.find(id="comparisons").get_text()
    assert "wilson score interval" in soup.find(id="methods").get_text()


def test_html_warnings_list_truncation_incomplete_and_suspicious(soup):
    w = soup.find(id="warnings").get_text(" ", strip=True)
    assert "stop-rule truncation" in w and "incomplete condition" in w and "aborted or invalid" in w
    assert "4 of 5 trials not run" in w
    assert "1 of 5 planned trials have no record yet" in w


def test_nan_is_never_zero_in_html(result):
    # The 5 s rotation condition has one trial: its std cell shows a dash.
    soup = report_soup(result.html.read_text())
    table = soup.find(id="rotation").find("table")
    header = [th.get_text() for th in table.find_all("th")]
    col = header.index("|angular error| std (deg)")
    cells = [tr.find_all("td")[col].get_text() for tr in table.find_all("tr")[1:]]
    assert "–" in cells
    assert not math.isnan(float(cells[0]))


@pytest.mark.parametrize("tests", [["velocity"], ["rotation"], ["push"], []])
def test_partial_campaigns_still_give_every_section(tmp_path, tests):
    g = load_golden()
    res = build_report_from_records(g[g["test"].isin(tests)], tmp_path, continuous_test="mannwhitney")
    soup = report_soup(res.html.read_text())
    for sid in SECTIONS:
        assert soup.find(id=sid) is not None, sid
    doc = json.loads(res.summary.read_text())
    assert all(c["test"].startswith(("Fisher", "Mann-Whitney")) for c in doc["comparisons"])
    assert bool(doc["push"]) == ("push" in tests)


def test_a_changed_campaign_folder_is_said_on_the_first_screen(tmp_path):
    """An edited schedule.csv is a warning above the verdict, naming the line that changed."""
    from paths import PROTOCOLS

    from sawbench.campaign import plan_campaign
    from sawbench.report import build_report

    camp = plan_campaign([PROTOCOLS / "push.yaml"], ["a", "b"], tmp_path / "c", seed=1)
    path = camp.path / "schedule.csv"
    lines = path.read_text().splitlines(keepends=True)
    assert ",+x,79,,200," in lines[1]
    lines[1] = lines[1].replace(",+x,79,,200,", ",+x,80,,200,")
    path.write_text("".join(lines))
    res = build_report([camp.path], tmp_path / "rep", formats=())
    flag = report_soup(res.html.read_text()).find(id="folder-problems")
    assert flag is not None and "force_n is '80', planned '79'" in flag.get_text()
    assert flag.find_parent("header") is not None  # on the first screen, above the verdict
