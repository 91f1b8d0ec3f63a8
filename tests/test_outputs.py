"""No command writes over a campaign's own files, or over another file unless told to; plan --force
deletes nothing it did not write."""
from __future__ import annotations

import sqlite3

import pytest

from sawbench.campaign import plan_campaign
from cli_run import run_cli
from sawbench.errors import CampaignError
from sawbench.records import record_trial



def run(argv, capsys) -> tuple[int, str]:
    """The command line as a user runs it: exit code and stderr."""
    code, _, err = run_cli(argv, capsys)
    return code, err


def _count(folder) -> int:
    return sqlite3.connect(folder / "store.sqlite").execute("SELECT COUNT(*) FROM records").fetchone()[0]


@pytest.mark.parametrize("target", ["store.sqlite", "results.csv", "campaign.yaml", "schedule.csv",
                                    "sheets/x.csv"])
def test_export_never_writes_over_the_campaigns_own_files(small_campaign, target, capsys):
    record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no"})
    before = {p: p.read_bytes() for p in small_campaign.path.rglob("*") if p.is_file() and "store.sqlite" not in p.name}
    out = small_campaign.path / target
    code, err = run(["export", str(small_campaign.path), "--out", str(out), "--overwrite"], capsys)
    assert code == 2 and "never writes over it" in err
    assert _count(small_campaign.path) == 1
    assert all(p.read_bytes() == b for p, b in before.items())


def test_export_and_schema_replace_an_existing_file_only_when_asked(small_campaign, tmp_path, capsys):
    out = tmp_path / "mine.csv"
    out.write_text("my notes\n")
    code, err = run(["export", str(small_campaign.path), "--out", str(out)], capsys)
    assert code == 2 and "pass --overwrite" in err and out.read_text() == "my notes\n"
    assert run(["export", str(small_campaign.path), "--out", str(out), "--overwrite"], capsys)[0] == 0
    assert out.read_text().startswith('"campaign_id","order",')
    schema = tmp_path / "s.json"
    schema.write_text("{}")
    assert run(["schema", "--out", str(schema)], capsys)[0] == 2 and schema.read_text() == "{}"
    assert run(["schema", "--out", str(schema), "--overwrite"], capsys)[0] == 0
    assert '"properties"' in schema.read_text()


def test_plan_force_deletes_nothing_it_did_not_write(small_campaign, small_push):
    folder = small_campaign.path
    (folder / "my_lab_notes.txt").write_text("do not lose me")
    (folder / "photos").mkdir()
    (folder / "photos" / "rig.jpg").write_bytes(b"\xff\xd8")
    with pytest.raises(CampaignError) as exc:
        plan_campaign([small_push], ["a"], folder, force=True)
    assert "my_lab_notes.txt" in str(exc.value) and "photos/" in str(exc.value)
    assert (folder / "my_lab_notes.txt").read_text() == "do not lose me" and (folder / "photos" / "rig.jpg").exists()
    (folder / "my_lab_notes.txt").unlink()
    (folder / "photos" / "rig.jpg").unlink()
    (folder / "photos").rmdir()
    again = plan_campaign([small_push], ["a", "b"], folder, force=True)  # only plan's files: replaced
    assert again.controllers == ["a", "b"] and (folder / ".sawbench-plan").is_file()
    listed = set((folder / ".sawbench-plan").read_text().split())
    assert {"campaign.yaml", "schedule.csv", "results.csv", "store.sqlite"} <= listed
    assert any(name.startswith("sheets/") for name in listed)


def test_markup_in_an_error_is_printed_as_typed(small_campaign, capsys):
    code, err = run(["record", str(small_campaign.path), "--trial", "push-a-+x-79N-200ms-r1", "--set", "fell=[/x]"],
                    capsys)
    assert code == 2 and "[/x]" in err


def test_exported_csv_text_cannot_run_as_a_formula(small_campaign, tmp_path):
    import pandas as pd

    from sawbench.records.progress import export_records
    record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no", "notes": "=HYPERLINK(\"http://x\")"})
    record_trial(small_campaign, "push-a-+x-79N-200ms-r2", {"fell": "no", "notes": "-2 steps", "operator": "@sam"})
    df = pd.read_csv(export_records(small_campaign.path, "csv", tmp_path / "r.csv"), keep_default_na=False)
    notes = dict(zip(df.trial_id, df.notes))
    assert notes["push-a-+x-79N-200ms-r1"] == "'=HYPERLINK(\"http://x\")" and notes["push-a-+x-79N-200ms-r2"] == "'-2 steps"
    assert "'@sam" in set(df.operator)
    assert (df.force_n > 0).all()  # numbers are left alone


@pytest.mark.parametrize("text,message", [("1,200", "ambiguous"), ("1_0", "expected a number"),
                                          ("inf", "expected a finite number")])
def test_numbers_a_person_did_not_mean_are_refused(small_campaign, text, message):
    from sawbench.errors import ValidationError
    with pytest.raises(ValidationError, match=message):
        record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no", "measured_force_n": text})
    rec = record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no", "measured_force_n": "78,5"})[0]
    assert rec.measured_force_n == 78.5  # a decimal comma is still a decimal comma
