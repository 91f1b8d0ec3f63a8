"""The shipped example reports are what the code produces now (docs/example_reports.py).

docs/digit-report and docs/default-biped-report carry the records they were made from;
their summary.json must have the current schema version, and its verdict and metric tables
must be what the report code computes from those records today. docs/digit.md's results
section must be the report's results.md. ``docs/regenerate_reports.py`` rebuilds them.
"""
import re
import sys

import pytest

from paths import REPO

sys.path.insert(0, str(REPO / "docs"))
import example_reports  # noqa: E402
import regenerate_reports  # noqa: E402

REPORTS = ["digit-report", "default-biped-report"]


@pytest.mark.parametrize("name", REPORTS)
def test_a_shipped_report_is_what_the_code_computes_from_its_records(name):
    problems = example_reports.check_example_report(REPO / "docs" / name)
    assert not problems, "\n".join(problems[:20]) + (f"\n... and {len(problems) - 20} more" if len(problems) > 20
                                                     else "")


@pytest.mark.parametrize("name", REPORTS)
def test_every_table_of_a_shipped_report_scrolls_in_its_own_box(name):
    """Read on a phone, a table wider than the screen scrolls inside its box, never the page
    (the layout itself is measured in Chromium by tests/report/test_first_screen.py)."""
    from bs4 import BeautifulSoup
    page = BeautifulSoup((REPO / "docs" / name / "report.html").read_text(encoding="utf-8"), "html.parser")
    loose = [str(t)[:120] for t in page.select("section:not(#verdict) table")
             if not {"table-scroll", "table-fit"} & set(t.parent.get("class", []))]
    assert not loose, loose


def test_the_digit_doc_quotes_the_generated_results():
    text = (REPO / "docs" / "digit.md").read_text(encoding="utf-8")
    section = re.search(re.escape(regenerate_reports.BEGIN) + r"(.*?)" + re.escape(regenerate_reports.END), text, re.S)
    assert section, "docs/digit.md lost its generated results section"
    results = (REPO / "docs" / "digit-report" / "results.md").read_text(encoding="utf-8")
    assert section.group(1).strip() == results.strip()


def test_the_check_finds_a_changed_number(tmp_path):
    import json
    import shutil

    copy = tmp_path / "report"
    shutil.copytree(REPO / "docs" / "digit-report", copy, ignore=shutil.ignore_patterns("figures"))  # it has verdict rows
    doc = json.loads((copy / "summary.json").read_text())
    row = next(r for r in doc["verdict"] if isinstance(r.get("p_value"), float) and r["p_value"] > 1e-3)
    row["p_value"] *= 1.5
    (copy / "summary.json").write_text(json.dumps(doc))
    problems = example_reports.check_example_report(copy)
    assert any("p_value" in p for p in problems)


def test_a_report_is_rebuilt_over_itself_keeping_the_scripts_own_files(tmp_path):
    from sawbench.campaign import plan_campaign

    camp = plan_campaign([REPO / "protocols" / "velocity.yaml"], ["a"], tmp_path / "c", seed=1)
    report = tmp_path / "r"
    example_reports.write_example_report([camp.path], report)
    (report / "runs.json").write_text('{"kept": 1}\n')
    example_reports.write_example_report([camp.path], report, keep=("runs.json",))  # again, over its own files
    assert (report / "runs.json").read_text() == '{"kept": 1}\n'
    assert example_reports.check_example_report(report) == []
