"""Exports that round-trip: every character of a note survives CSV (read back with Python's
csv, pandas and, where installed, LibreOffice), whole numbers stay whole in every format."""
from __future__ import annotations

import csv
import json
import shutil
import subprocess

import pandas as pd
import pytest

from sawbench.records import record_trial
from sawbench.records.progress import export_records

#: Every control character (NUL to US and DEL), quotes, the delimiter, and formula text after line breaks.
NOTE = "".join(chr(i) for i in range(32)) + "\x7f\"quoted\", 'single'; a\r=1+1\n+2\r\n-3\n@SUM(A1)\t=HYPERLINK(\"x\")"


@pytest.fixture
def exported_campaign(small_campaign):
    record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no", "steps_taken": "2", "notes": NOTE})
    record_trial(small_campaign, "push-a-+x-79N-200ms-r2", {"fell": "yes", "notes": "plain"})
    record_trial(small_campaign, "push-a-+x-79N-200ms-r2", {"fell": "no", "steps_taken": "3"}, reason="video")
    return small_campaign


def test_csv_keeps_every_character_and_every_row(exported_campaign, tmp_path):
    out = export_records(exported_campaign.path, "csv", tmp_path / "r.csv")
    with open(out, newline="", encoding="utf-8") as fh:
        table = list(csv.reader(fh))
    header, rows = table[0], table[1:]
    assert len(rows) == exported_campaign.n_trials and {len(r) for r in rows} == {len(header)}
    by_id = {r[header.index("trial_id")]: dict(zip(header, r)) for r in rows}
    assert by_id["push-a-+x-79N-200ms-r1"]["notes"] == NOTE
    df = pd.read_csv(out, keep_default_na=False, dtype=str)
    assert df.shape == (exported_campaign.n_trials, len(header))
    assert df.set_index("trial_id").loc["push-a-+x-79N-200ms-r1", "notes"] == NOTE


def test_csv_still_guards_a_cell_that_starts_as_a_formula_but_not_sawbenchs_own_names(small_campaign, tmp_path):
    record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no", "notes": "=1+1", "operator": "@sam"})
    df = pd.read_csv(export_records(small_campaign.path, "csv", tmp_path / "r.csv"), keep_default_na=False,
                     dtype=str).set_index("trial_id")
    assert df.loc["push-a-+x-79N-200ms-r1", "notes"] == "'=1+1" and df.loc["push-a-+x-79N-200ms-r1", "operator"] == "'@sam"
    assert df.loc["push-a-+x-79N-200ms-r1", "direction"] == "+x"  # a direction, never a formula: as planned
    assert df.loc["push-b--y-79N-200ms-r1", "condition_id"] == "-y-79N-200ms"


@pytest.mark.skipif(shutil.which("soffice") is None, reason="LibreOffice (soffice) is not installed")
def test_libreoffice_reads_the_same_rows_and_cells(exported_campaign, tmp_path):
    out = export_records(exported_campaign.path, "csv", tmp_path / "r.csv")
    converted = tmp_path / "lo"
    subprocess.run(["soffice", "--headless", f"-env:UserInstallation=file://{tmp_path}/profile",
                    "--infilter=CSV:44,34,76,1", "--convert-to", "csv:Text - txt - csv (StarCalc):44,34,76,1,,0,true,true",
                    "--outdir", str(converted), str(out)], check=True, capture_output=True, timeout=300)
    with open(out, newline="", encoding="utf-8") as fh:
        ours = list(csv.reader(fh))
    with open(converted / "r.csv", newline="", encoding="utf-8") as fh:
        theirs = list(csv.reader(fh))
    assert len(theirs) == len(ours) and [len(r) for r in theirs] == [len(r) for r in ours]
    i = ours[0].index("notes")
    note = next(r[i] for r in theirs if r[ours[0].index("trial_id")] == "push-a-+x-79N-200ms-r1")
    # LibreOffice keeps each cell whole; it stores a line break as LF and drops NUL, as it does for any text
    assert note == NOTE.replace("\r\n", "\n").replace("\r", "\n").replace("\x00", "")
    assert "=1+1" in note  # text, never computed


@pytest.mark.parametrize("fmt", ["csv", "parquet", "jsonl"])
@pytest.mark.parametrize("all_versions", [False, True])
def test_whole_numbers_are_exported_as_integers(exported_campaign, tmp_path, fmt, all_versions):
    out = export_records(exported_campaign.path, fmt, tmp_path / f"r.{fmt}", all_versions=all_versions)
    if fmt == "csv":
        with open(out, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        steps = {r["steps_taken"] for r in rows}
        versions = {r["version"] for r in rows}
        assert {"2", "3"} <= steps and not any("." in s for s in steps | versions)
    elif fmt == "parquet":
        df = pd.read_parquet(out)
        assert str(df["steps_taken"].dtype) == "Int64" and str(df["version"].dtype) == "Int64"
    else:
        rows = [json.loads(line) for line in out.read_text().splitlines()]
        assert {type(r["version"]) for r in rows if r["version"] is not None} == {int}
        assert {r["steps_taken"] for r in rows} >= {2, 3} and all(
            isinstance(r["steps_taken"], int) for r in rows if r["steps_taken"] is not None)
