"""An import does bounded work whatever the file holds, and says what to do with a blank template."""
from __future__ import annotations

import pytest

from sawbench.cli.main import main
from sawbench.errors import ValidationError
from sawbench.records import Store, import_results
from sawbench.records.importer import MAX_PROBLEMS


def test_many_unknown_trials_stop_the_screening_and_are_counted(small_campaign, tmp_path):
    n = 20_000
    csv = tmp_path / "r.csv"
    csv.write_text("trial_id,fell\n" + "".join(f"push-z-+x-{i}N-200ms-r1,no\n" for i in range(n)))
    with pytest.raises(ValidationError) as err:
        import_results(small_campaign, csv)
    text = str(err.value)
    assert f"{MAX_PROBLEMS} bad row(s) shown, stopped after {MAX_PROBLEMS} ({n:,} rows in all not imported" in text
    assert f"{n - MAX_PROBLEMS:,} more row(s) name trials this campaign does not plan" in text
    assert text.count("\n  - ") == MAX_PROBLEMS and "did you mean" in text  # close matches for the first few only
    with Store.open(small_campaign.path, read_only=True) as st:
        assert st.count() == 0


def test_good_rows_after_the_limit_are_counted_not_imported(small_campaign, tmp_path):
    good = [t.trial_id for t in small_campaign.schedule][:3]
    csv = tmp_path / "r.csv"
    csv.write_text("trial_id,fell\n" + "".join(f"nope-{i},no\n" for i in range(MAX_PROBLEMS))
                   + "".join(f"{t},no\n" for t in good))
    with pytest.raises(ValidationError, match="3 more filled row\\(s\\) were not checked"):
        import_results(small_campaign, csv)


def test_a_blank_template_says_no_row_is_filled_and_how_to_fill_one(small_campaign, capsys):
    result = import_results(small_campaign, small_campaign.path / "results.csv")
    assert result.filled == 0 and result.stored == []
    main(["record", str(small_campaign.path), "--import", str(small_campaign.path / "results.csv")])
    out = capsys.readouterr().out
    assert "no row is filled in" in out and "fell (yes or no)" in out and "--trial TRIAL_ID --set fell=no" in out


def test_a_filled_template_still_reports_its_counts(small_campaign, capsys, tmp_path):
    tid = small_campaign.schedule[0].trial_id
    csv = tmp_path / "r.csv"
    csv.write_text(f"trial_id,fell\n{tid},no\n")
    main(["record", str(small_campaign.path), "--import", str(csv)])
    assert f"imported 1 trial(s) from {csv}" in capsys.readouterr().out
