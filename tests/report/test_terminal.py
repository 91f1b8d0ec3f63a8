"""The verdict table printed by ``sawbench report`` and ``sawbench demo``."""
import io
import json
import re

from rich.console import Console

from sawbench.report.summary import verdict_rows
from sawbench.report.render.terminal import NO_VERDICT, print_verdict, print_verdict_from_summary, verdict_table

from .verdict_fixture import ROWS


def _render(rows, width):
    console = Console(width=width, file=io.StringIO(), color_system=None, record=True)
    print_verdict(rows, console)
    return console.export_text()


def test_table_has_the_promised_columns():
    table = verdict_table(verdict_rows(ROWS))
    assert [c.header for c in table.columns] == ["metric", "group", "a vs b (n)", "effect (CI)", "Holm p",
                                                 "statement"]
    assert table.row_count == len(ROWS)


def test_the_findings_come_first_then_every_row():
    text = _render(verdict_rows(ROWS), 100)
    head = text.index("Findings (hold after Holm's adjustment)")
    first = text.index("1. single_contact withstands 1.82x the sideways (+y) impulse of clock")
    second = text.index("2. single_contact withstands at least 1.10x the forward (+x) impulse of clock")
    assert head < first < second < text.index("Every comparison")
    # what was not found and what could not be told are one line each, before the rows
    assert text.index("No detectable difference in 1 comparison") < text.index("Every comparison")
    assert text.index("1 comparison could not be told apart") < text.index("Every comparison")


def test_fits_100_characters_and_holds_every_statement_word():
    text = _render(verdict_rows(ROWS), 100)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 100
    words = re.findall(r"\S+", text)
    for row in ROWS:
        for word in row["statement"].split():
            # a word may be folded across lines only if it is longer than the column
            assert word in words or len(word) > 20, word


def test_wide_terminal_shows_each_statement_on_one_line():
    text = _render(verdict_rows(ROWS), 400)
    for row in ROWS:
        assert row["statement"] in text, row["statement"]
    assert "single_contact (sim)" in text and "vs clock (sim)" in text and "(n = 20 vs 20)" in text
    # the effect on one line, its interval and level on the next
    first = next(line for line in text.splitlines() if "1.82×" in line and "Findings" not in line)
    assert "(1.6–2, 98.8 %)" not in first and "(1.6–2, 98.8 %)" in text
    assert "≥ 1.1×" in text  # the one-sided bound of a ratio
    assert "-0.01 m/s" in text and "(-0.04 to 0.02," in text and "97.5 %)" in text


def test_narrow_console_gets_blocks_that_lose_no_word():
    """80 columns (a standard terminal, and rich's width for a file or pipe): a table would crop the sentences."""
    rows = verdict_rows(ROWS)
    text = _render(rows, 80)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert "statement" not in text  # no table header
    words = re.findall(r"\S+", text)
    for row in rows:
        for word in row["statement"].split():
            assert word in words, word
    # each row: what is compared with n, then its effect with the interval, level and p-values, indented
    assert "impulse tolerance (J50), +y: single_contact (sim) vs clock (sim) (n = 20 vs 20)" in text
    at = lines.index(next(line for line in lines if line.startswith("impulse tolerance (J50), +y")))
    assert lines[at + 1].startswith("  ratio 1.82× (98.8 % CI 1.6–2); p < 0.001, Holm p < 0.001")
    assert lines[at + 2].startswith("  " + ROWS[0]["statement"].split()[0])
    assert "difference -0.01 m/s (97.5 % CI -0.04 to 0.02)" in text


def test_rows_from_the_computation_and_from_summary_json_print_alike(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text(json.dumps({"verdict": verdict_rows(ROWS)}))
    console = Console(width=120, file=io.StringIO(), color_system=None, record=True)
    print_verdict_from_summary(path, console)
    assert console.export_text() == _render(ROWS, 120)


def test_no_rows_prints_why():
    assert _render([], 300).strip() == NO_VERDICT
    console = Console(width=100, file=io.StringIO(), color_system=None, record=True)
    print_verdict([], console, "No verdict: only a (sim) has run trials [b]")
    assert console.export_text().strip() == "No verdict: only a (sim) has run trials [b]"  # markup printed as it is


VELOCITY = """schema_version: 1
test: velocity
name: velocity
velocity_x_m_s: 1.0
velocity_y_m_s: 0.0
duration_s: 10
trials: 2
settle_after_s: 3.0
"""


def test_report_command_ends_with_the_verdict(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from sawbench.campaign import load_campaign, plan_campaign
    from sawbench.cli.main import app
    from sawbench.records import record_trial
    from sawbench.report import build

    (tmp_path / "velocity.yaml").write_text(VELOCITY)
    camp = tmp_path / "camp"
    plan_campaign([tmp_path / "velocity.yaml"], ["a", "b"], camp, robot="digit")
    for ctrl, distances in (("a", ("10.1", "10.3")), ("b", ("9.6", "9.9"))):
        for r, d in enumerate(distances, start=1):
            record_trial(load_campaign(camp), f"velocity-{ctrl}-1mps-0mps-10s-r{r}", {"distance_m": d})
    monkeypatch.setattr(build, "compute_verdict", lambda records, continuous_test="welch": ROWS)
    result = CliRunner().invoke(app, ["report", str(camp), "--out", str(tmp_path / "rep")], env={"COLUMNS": "100"})
    assert result.exit_code == 0, result.output
    out = result.output
    assert out.index("summary:") < out.index("Verdict")
    words = re.findall(r"\S+", out[out.index("Verdict"):])
    for row in ROWS:
        assert all(w in words or len(w) > 20 for w in row["statement"].split()), row["statement"]
    assert max(len(line) for line in out.splitlines()) <= 100
    assert out.index("Findings") < out.index("Every comparison")
    assert json.loads((tmp_path / "rep" / "summary.json").read_text())["verdict"][0]["statement"] == ROWS[0]["statement"]


def test_computed_verdict_of_the_golden_campaign_prints_every_statement():
    from sawbench.report.build import compute_verdict

    from .conftest import load_golden

    rows = verdict_rows(compute_verdict(load_golden()))
    assert rows
    text = _render(rows, 100)
    assert max(len(line) for line in text.splitlines()) <= 100
    words = re.findall(r"\S+", text)
    for row in rows:
        missing = [w for w in row["statement"].split() if w not in words and len(w) <= 20]
        assert not missing, (row["statement"], missing)
    wide = _render(rows, 500)
    for row in rows:
        assert row["statement"] in wide


def test_demo_command_ends_with_the_verdict(tmp_path, monkeypatch):
    """The demo's own simulation is replaced by a written report; what is checked is the printing."""
    from types import SimpleNamespace

    from typer.testing import CliRunner

    import sawbench.demo
    from sawbench.cli.main import app

    report = tmp_path / "report"
    report.mkdir()
    (report / "summary.json").write_text(json.dumps({"verdict": verdict_rows(ROWS)}))
    fake = SimpleNamespace(campaign_dir=tmp_path / "campaign", report_dir=report, report_html=report / "report.html",
                           trials_run=3, trials_not_run=2, controllers={"base": "default", "quick": "default"})
    monkeypatch.setattr(sawbench.demo, "run_demo", lambda *a, **k: fake)
    result = CliRunner().invoke(app, ["demo", "--out", str(tmp_path)], env={"COLUMNS": "100"})
    assert result.exit_code == 0, result.output
    out = result.output
    assert out.index("report:") < out.index("Verdict")
    words = re.findall(r"\S+", out[out.index("Verdict"):])
    for row in ROWS:
        assert all(w in words or len(w) > 20 for w in row["statement"].split()), row["statement"]


def test_repeated_reason_parts_are_said_once():
    from sawbench.report.render.verdict_text import reason_text

    row = {"reason": "J50 interval unbounded (Fieller: slope; not below zero); extrapolated; "
                     "J50 interval unbounded (Fieller: slope; not below zero)"}
    assert reason_text(row) == "J50 interval unbounded (Fieller: slope; not below zero); extrapolated"
    assert reason_text({"reason": None}) == ""
