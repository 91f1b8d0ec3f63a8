"""summary.json's verdict list and the inf/null rule (docs/summary-json.md, schema version 3)."""
import json
import math
from datetime import datetime, timezone

import pandas as pd
import pytest
from bs4 import BeautifulSoup

from sawbench.report import build, build_report_from_records
from sawbench.report.summary import (
    SCHEMA_VERSION,
    VERDICT_METRICS,
    VERDICT_FIELDS,
    build_summary,
    jsonable,
    verdict_problems,
    verdict_rows,
    write_summary,
)

from .conftest import load_golden, report_soup
from .verdict_fixture import CLOCK, ROWS, SINGLE


def test_schema_version_is_3():
    assert SCHEMA_VERSION == 3


@pytest.mark.parametrize("value, expected", [
    (math.inf, "inf"), (-math.inf, "-inf"), (float("nan"), None), (2.5, 2.5), (None, None), (pd.NA, None),
    ([1.0, math.inf], [1.0, "inf"]), ({"x": -math.inf}, {"x": "-inf"}),
])
def test_jsonable_writes_infinity_as_a_string_and_nan_as_null(value, expected):
    assert jsonable(value) == expected
    import numpy as np
    if isinstance(value, float):
        assert jsonable(np.float64(value)) == expected


def test_verdict_rows_keep_field_order_inf_strings_and_reasons():
    rows = verdict_rows(ROWS)
    assert [list(r)[: len(VERDICT_FIELDS)] for r in rows] == [VERDICT_FIELDS] * len(ROWS)
    assert rows[1]["ci_high"] == "inf" and rows[1]["ci_low"] == 1.1
    # a defined row has reason null; the undefined one keeps the reason it was given
    assert rows[0]["reason"] is None
    assert rows[3]["p_value"] is None and rows[3]["ci_low"] is None
    assert rows[3]["reason"].startswith("both sides constant")
    assert verdict_problems(rows) == []


def test_a_null_without_a_reason_gets_one_naming_the_fields():
    row = dict(ROWS[2], ci_low=math.nan, ci_high=None)
    row.pop("reason", None)
    out = verdict_rows([row])[0]
    assert out["ci_low"] is None and out["ci_high"] is None
    assert out["reason"] == "undefined: ci_low, ci_high"
    assert verdict_problems([out]) == []


def test_verdict_rows_accept_a_dataframe():
    assert verdict_rows(pd.DataFrame(ROWS)) == verdict_rows(ROWS)


@pytest.mark.parametrize("change, needle", [
    ({"p_value": None, "reason": None}, "p_value is null without a reason"),
    ({"ci_high": "Infinity"}, "only 'inf' and '-inf'"),
    ({"metric": "speed"}, "metric 'speed' is not one of"),
    ({"effect": "odds"}, "effect 'odds'"),
    ({"better": "someone else"}, "better 'someone else' is neither a"),
    ({"claim": "winner", "better": None}, "claim 'winner' is not one of"),
    ({"ci_level": 1.5}, "ci_level must be a confidence level"),
    ({"n_a": 2.0}, "n_a must be an integer"),
    ({"in_family": "yes"}, "in_family must be true or false"),
    ({"p_value_holm": 1.5}, "p_value_holm = 1.5 is not a probability"),
    ({"statement": None}, "statement must be a string"),
])
def test_verdict_problems_name_row_and_field(change, needle):
    row = dict(verdict_rows(ROWS)[0], **change)
    problems = verdict_problems([row])
    assert len(problems) == 1 and needle in problems[0]
    assert problems[0].startswith("verdict[0] (")


def test_written_summary_is_strict_json_with_inf_strings(tmp_path):
    tables = {"comparisons": pd.DataFrame([{"kind": "controllers", "metric": "push_success", "statistic": math.inf,
                                            "p_value": 0.4}])}
    doc = build_summary(tables, [], pd.DataFrame(), "0", datetime(2025, 1, 1, tzinfo=timezone.utc), verdict=ROWS)
    text = write_summary(doc, tmp_path / "summary.json").read_text()
    assert "Infinity" not in text and "NaN" not in text
    back = json.loads(text)
    # defect 8d: the infinite odds ratio is "inf", as the CSV and the HTML show it, not null
    assert back["comparisons"][0]["statistic"] == "inf"
    assert back["verdict"][1]["ci_high"] == "inf"
    assert verdict_problems(back["verdict"]) == []
    assert [r["statement"] for r in back["verdict"]] == [r["statement"] for r in ROWS]


def test_golden_odds_ratio_inf_is_inf_in_json_csv_and_html(tmp_path):
    res = build_report_from_records(load_golden(), tmp_path)
    doc = json.loads(res.summary.read_text())
    csv = pd.read_csv(res.tables["comparisons"])
    inf_csv = csv[csv["statistic"] == math.inf]
    assert not inf_csv.empty  # the golden campaign has a Fisher test with a zero cell
    json_stats = [c["statistic"] for c in doc["comparisons"]]
    assert json_stats.count("inf") == len(inf_csv)
    assert None not in [c["statistic"] for c in doc["comparisons"] if c["p_value"] is not None]
    assert "∞" in report_soup(res.html.read_text()).find(id="comparisons").get_text()


@pytest.fixture(scope="module")
def report_with_rows(tmp_path_factory):
    """The golden report with the hand-written verdict rows in place of the computed ones."""
    mp = pytest.MonkeyPatch()
    mp.setattr(build, "compute_verdict", lambda records, continuous_test="welch": ROWS)
    try:
        res = build_report_from_records(load_golden(), tmp_path_factory.mktemp("verdict"),
                                        generated_at=datetime(2025, 4, 1, tzinfo=timezone.utc))
    finally:
        mp.undo()
    return res


def test_report_summary_and_csv_hold_the_verdict(report_with_rows):
    doc = json.loads(report_with_rows.summary.read_text())
    assert doc["schema_version"] == 3
    assert len(doc["verdict"]) == len(ROWS) and verdict_problems(doc["verdict"]) == []
    csv = pd.read_csv(report_with_rows.tables["verdict"])
    assert list(csv.columns) == VERDICT_FIELDS
    assert csv.loc[1, "ci_high"] == math.inf  # pandas reads "inf" back as infinity
    assert csv.loc[3, "reason"].startswith("both sides constant")


def test_verdict_is_the_first_section_and_warnings_the_last(report_with_rows):
    soup = report_soup(report_with_rows.html.read_text())
    sections = [s["id"] for s in soup.find_all("section")]
    assert sections[0] == "verdict" and sections[1] == "campaigns" and sections[-1] == "warnings"
    # nothing but the title block comes before the verdict
    body = [t for t in soup.body.find_all(recursive=False)]
    assert [t.name for t in body[:2]] == ["header", "section"] and body[1]["id"] == "verdict"
    assert soup.find(id="header").find("table") is None


def test_verdict_table_shows_values_n_effect_claim_and_statement(report_with_rows):
    soup = report_soup(report_with_rows.html.read_text())
    rows = soup.find(id="verdict").select("table.verdict tbody tr")
    assert len(rows) == len(ROWS)
    cells = {tr["data-metric"] + " " + (tr.select_one("span.group").get_text() if tr.select_one("span.group")
                                        else "all"): tr for tr in rows}
    lateral = cells["push_impulse_tolerance +y"]
    text = lateral.get_text(" ", strip=True)
    for needle in (SINGLE, CLOCK, "62 N·s", "34 N·s", "n = 20 vs 20", "ratio 1.82× (98.8 % CI 1.6–2)",
                   "likelihood-ratio test", "< 0.001", ROWS[0]["statement"]):
        assert needle in text, needle
    assert "claim-finding" in lateral["class"]
    bound = cells["push_impulse_tolerance +x"]
    assert bound.select_one("td.effect").get_text() == "ratio ≥ 1.1× (one-sided 98.3 % bound)"
    assert "more than 107 N·s" in bound.get_text(" ", strip=True)
    vel = cells["velocity_abs_error_m_s all"]
    assert vel.select_one("td.effect").get_text() == "difference -0.01 m/s (97.5 % CI -0.04 to 0.02)"
    assert "0.82" in vel.select_one("td.holm").get_text() and "claim-no_difference" in vel["class"]
    drift = cells["rotation_drift_m 5 s"]
    assert "not in family" in drift.select_one("td.holm").get_text()
    assert "both sides constant" in drift.get_text(" ", strip=True)
    # rows are listed in the registry's metric order: tolerance first, drift before velocity
    assert [tr["data-metric"] for tr in rows] == ["push_impulse_tolerance"] * 2 + ["rotation_drift_m",
                                                                                   "velocity_abs_error_m_s"]
    # the headline lists the findings first, strongest evidence first
    heads = [a.get_text() for a in soup.select("#headline ol.findings a.head")]
    assert heads == ["single_contact withstands 1.82x the sideways (+y) impulse of clock",
                     "single_contact withstands at least 1.10x the forward (+x) impulse of clock"]


def test_warnings_are_collapsed_with_counts(report_with_rows):
    soup = report_soup(report_with_rows.html.read_text())
    section = soup.find(id="warnings")
    details = section.find_all("details")
    assert details and not any(d.has_attr("open") for d in details)
    doc = json.loads(report_with_rows.summary.read_text())
    per_cat = pd.Series([w["category"] for w in doc["warnings"]]).value_counts()
    for d in details:
        summary = d.find("summary").get_text(" ", strip=True)
        cat = d.find("summary").find("strong").get_text()
        assert summary == f"{cat} ({per_cat[cat]})"
    assert section.find("h2").get_text() == f"Warnings ({len(doc['warnings'])})"


def test_no_verdict_says_why(tmp_path):
    g = load_golden()
    res = build_report_from_records(g[g["controller"] == "b"], tmp_path)
    soup = report_soup(res.html.read_text())
    doc = json.loads(res.summary.read_text())
    assert doc["verdict"] == []
    why = "No verdict: only b (hardware) has run trials"
    assert doc["verdict_empty_reason"].startswith(why) and why in soup.find(id="verdict").get_text()


@pytest.fixture(scope="module")
def golden_report(tmp_path_factory):
    return build_report_from_records(load_golden(), tmp_path_factory.mktemp("golden-verdict"),
                                     generated_at=datetime(2025, 4, 1, tzinfo=timezone.utc))


def test_computed_verdict_keeps_the_contract_in_json_csv_and_html(golden_report):
    doc = json.loads(golden_report.summary.read_text())
    rows = doc["verdict"]
    assert rows and verdict_problems(rows) == []
    # both kinds of pair: a against b (hardware), and a's hardware against its simulation
    assert {(r["a"], r["b"]) for r in rows} == {("a (hardware)", "b (hardware)"), ("a (hardware)", "a (sim)")}
    csv = pd.read_csv(golden_report.tables["verdict"])
    assert list(csv.columns[: len(VERDICT_FIELDS)]) == VERDICT_FIELDS and len(csv) == len(rows)
    soup = report_soup(golden_report.html.read_text())
    shown = [td.get_text(" ", strip=True) for td in soup.select("#verdict td.statement")]
    assert len(shown) == len(rows)
    for r in rows:
        assert any(s.startswith(r["statement"]) for s in shown), r["statement"]
    # a row is highlighted exactly when it is a finding, and only findings name a better side
    marked = [tr for tr in soup.select("#verdict tbody tr") if "claim-finding" in tr["class"]]
    assert len(marked) == sum(r["better"] is not None for r in rows) == sum(r["claim"] == "finding" for r in rows)


def test_the_metric_names_are_the_documented_contract():
    # docs/summary-json.md: the metric of a verdict row is one of these, in this order
    assert VERDICT_METRICS == ("push_impulse_tolerance", "push_success", "rotation_abs_error_deg",
                               "rotation_median_abs_error_deg", "rotation_drift_m", "velocity_abs_error_m_s",
                               "energy_j_per_m", "cost_of_transport")
