"""Recording: trial by trial, by import, corrections, stop rule, plausibility."""
from __future__ import annotations

import csv

import pytest

from paths import PROTOCOLS
from sawbench.campaign import load_campaign, plan_campaign
from sawbench.errors import CampaignError, StoreError, ValidationError
from sawbench.records import Store, import_results, load_records, record_trial
from sawbench.records.progress import progress_table


def _fill(path, outcomes: dict[str, dict]):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
        fields = list(rows[0].keys())
    for r in rows:
        r.update(outcomes.get(r["trial_id"], {}))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


def _paper_push(tmp_path, name="c"):
    return plan_campaign([PROTOCOLS / "push.yaml"], ["a"], tmp_path / name)


def falls(row) -> bool:
    """A made-up robot: falls for impulses above 40 N·s, and on the 2nd repeat of 150 N x 200 ms."""
    return float(row.impulse_ns) > 40 or row.condition_id == "+x-150N-200ms" and row.repeat == 2


def _expected_not_run(campaign):
    skipped = set()
    for r in campaign.schedule:
        first_fail = min((q.repeat for q in campaign.schedule
                          if q.condition_id == r.condition_id and falls(q)), default=None)
        if first_fail is not None and r.repeat > first_fail:
            skipped.add(r.trial_id)
    return skipped


def test_whole_paper_push_campaign_trial_by_trial_and_by_import_agree(tmp_path):
    one = _paper_push(tmp_path, "one")
    for row in sorted(one.schedule, key=lambda r: r.order):
        with Store.open(one.path) as st:
            if st.latest(row.trial_id) is not None:
                continue
        record_trial(one, row.trial_id, {"fell": "yes" if falls(row) else "no"})
    two = _paper_push(tmp_path, "two")
    expected_skip = _expected_not_run(two)
    _fill(two.path / "results.csv", {r.trial_id: {"fell": "yes" if falls(r) else "no"}
                                     for r in two.schedule if r.trial_id not in expected_skip})
    import_results(two, two.path / "results.csv")
    a, b = load_records(one.path), load_records(two.path)
    assert (a.status == "pending").sum() == 0 and (b.status == "pending").sum() == 0
    assert set(a[a.status == "not_run"].trial_id) == expected_skip == set(b[b.status == "not_run"].trial_id)
    assert a.set_index("trial_id").fell.equals(b.set_index("trial_id").fell)
    table = progress_table(one.path).set_index("controller")
    assert table.loc["a", "not_run"] == len(expected_skip) > 0
    assert table.loc["a", "done"] == 480 - len(expected_skip)


def test_correction_adds_a_version_with_reason(small_campaign):
    tid = "push-a-+x-79N-200ms-r1"
    record_trial(small_campaign, tid, {"fell": "no"})
    with pytest.raises(ValidationError, match="needs --reason"):
        record_trial(small_campaign, tid, {"fell": "yes"})
    record_trial(small_campaign, tid, {"fell": "yes"}, reason="video shows a knee touch")
    with Store.open(small_campaign.path) as st:
        hist = st.history(tid)
    assert [(r.version, r.fell, r.reason) for r in hist] == [(1, False, None), (2, True, "video shows a knee touch")]
    assert load_records(small_campaign.path).set_index("trial_id").loc[tid, "fell"] is True


def test_unknown_trial_suggests_close_ids(small_campaign):
    with pytest.raises(CampaignError, match="did you mean push-a-\\+x-79N-200ms-r1"):
        record_trial(small_campaign, "push-a-+x-79N-200ms-r11", {"fell": "no"})


@pytest.mark.parametrize("trial, values, needle", [
    ("push-a-+x-79N-200ms-r1", {"fell": "maybe"}, "expected yes/no"),
    ("push-a-+x-79N-200ms-r1", {"distance_m": "3"}, "not an outcome of a push trial"),
    ("push-a-+x-79N-200ms-r1", {"steps_taken": "1.5"}, "whole number"),
    ("push-a-+x-79N-200ms-r1", {}, "needs fell"),
    ("push-a-+x-79N-200ms-r1", {"status": "skipped"}, "expected one of done"),
])
def test_bad_values_are_refused_with_a_reason(small_campaign, trial, values, needle):
    with pytest.raises(ValidationError, match=needle):
        record_trial(small_campaign, trial, values)
    with Store.open(small_campaign.path) as st:
        assert st.count() == 0


@pytest.fixture
def walk_campaign(tmp_path):
    return plan_campaign([PROTOCOLS / "rotation.yaml", PROTOCOLS / "velocity.yaml"], ["a"], tmp_path / "w")


@pytest.mark.parametrize("trial, values, needle", [
    ("rotation-a-0.5rads-30s-r1", {"angle_error_deg": "1", "drift_m": "40"}, "drift_m 40 m is implausible"),
    ("rotation-a-0.5rads-5s-r1", {"actual_rotation_deg": "2.5", "drift_m": "0"}, "looks like radians"),
    ("rotation-a-0.5rads-5s-r1", {"drift_m": "-0.1", "angle_error_deg": "1"}, "greater than or equal to 0"),
    ("velocity-a-1mps-0mps-10s-r1", {"distance_m": "-9.5"}, "negative"),
    ("velocity-a-1mps-0mps-10s-r1", {"distance_m": "950"}, "cm or feet"),
    ("velocity-a-1mps-0mps-10s-r1", {"distance_m": "nan"}, "finite"),
])
def test_unit_slips_are_refused_unless_allowed(walk_campaign, trial, values, needle):
    with pytest.raises(ValidationError, match=needle):
        record_trial(walk_campaign, trial, values)
    if "greater than" in needle or "finite" in needle or "40 m" in needle:
        return  # impossible values stay refused even when suspicious ones are allowed
    stored = record_trial(walk_campaign, trial, values, allow_suspicious=True)
    assert "suspicious" in stored[0].notes


def test_rotation_error_is_derived_from_actual(walk_campaign):
    rec = record_trial(walk_campaign, "rotation-a-0.5rads-5s-r1", {"actual_rotation_deg": "140", "drift_m": "0.05"})[0]
    assert rec.angle_error_deg == pytest.approx(140 - 2.5 * 180 / 3.141592653589793, abs=1e-4)
    with pytest.raises(ValidationError, match="disagrees"):
        record_trial(walk_campaign, "rotation-a-0.5rads-5s-r2",
                     {"actual_rotation_deg": "140", "angle_error_deg": "3", "drift_m": "0"})


def test_import_is_all_or_nothing_and_lists_every_bad_row(small_campaign):
    path = small_campaign.path / "results.csv"
    ids = [r.trial_id for r in small_campaign.schedule]
    _fill(path, {ids[0]: {"fell": "no"}, ids[1]: {"fell": "perhaps"}, ids[2]: {"fell": "no"},
                 ids[4]: {"fell": "no", "drift_m": "0.2"}})
    with pytest.raises(ValidationError) as exc:
        import_results(small_campaign, path)
    problems = exc.value.problems
    assert len(problems) == 2
    assert problems[0].startswith(f"{path}:3:") and "yes/no" in problems[0]
    assert problems[1].startswith(f"{path}:6:") and "drift_m" in problems[1]
    with Store.open(small_campaign.path) as st:
        assert st.count() == 0


def test_import_rejects_unknown_columns_and_duplicates(small_campaign, tmp_path):
    bad = tmp_path / "r.csv"
    bad.write_text("trial_id,fel\npush-a-+x-79N-200ms-r1,no\n")
    with pytest.raises(ValidationError, match="line 1: unknown column"):
        import_results(small_campaign, bad)
    dup = tmp_path / "d.csv"
    dup.write_text("trial_id,fell\npush-a-+x-79N-200ms-r1,no\npush-a-+x-79N-200ms-r1,yes\n")
    with pytest.raises(ValidationError, match="appears again"):
        import_results(small_campaign, dup)


def test_newer_store_is_refused(small_campaign):
    import sqlite3
    with sqlite3.connect(small_campaign.path / "store.sqlite") as db:
        db.execute("UPDATE meta SET value='99' WHERE key='schema_version'")
    with pytest.raises(StoreError, match="newer than this sawbench"):
        Store.open(small_campaign.path)


def test_store_uses_wal(small_campaign):
    import sqlite3
    with sqlite3.connect(small_campaign.path / "store.sqlite") as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_folder_alone_rebuilds(small_campaign, tmp_path):
    import shutil
    record_trial(small_campaign, "push-b-+x-79N-200ms-r1", {"fell": "no", "notes": "ok"})
    copy = tmp_path / "copied"
    shutil.copytree(small_campaign.path, copy)
    df = load_records(copy)
    assert df.set_index("trial_id").loc["push-b-+x-79N-200ms-r1", "notes"] == "ok"
    assert load_campaign(copy).campaign_id == small_campaign.campaign_id


def test_reimporting_a_growing_sheet_adds_only_new_rows(small_campaign):
    path = small_campaign.path / "results.csv"
    ids = [r.trial_id for r in small_campaign.schedule]
    _fill(path, {ids[0]: {"fell": "no"}})
    assert import_results(small_campaign, path).imported == [ids[0]]
    _fill(path, {ids[1]: {"fell": "no"}})
    result = import_results(small_campaign, path)
    assert result.imported == [ids[1]] and result.unchanged == [ids[0]]
    _fill(path, {ids[0]: {"fell": "yes"}})  # a changed row is a correction
    with pytest.raises(ValidationError, match="needs --reason"):
        import_results(small_campaign, path)
    result = import_results(small_campaign, path, reason="re-watched the video")
    assert result.imported == [ids[0]] and result.not_run_by_stop_rule == [ids[2]]
    with Store.open(small_campaign.path) as st:
        assert [r.version for r in st.history(ids[0])] == [1, 2]


def test_csv_with_a_broken_quote_is_refused(small_campaign, tmp_path):
    bad = tmp_path / "q.csv"
    bad.write_text('trial_id,fell\n"push-a-+x-79N-200ms-r1,no\n')
    with pytest.raises(ValidationError, match="not a readable CSV file"):
        import_results(small_campaign, bad)
    dup = tmp_path / "h.csv"
    dup.write_text("trial_id,fell,fell\npush-a-+x-79N-200ms-r1,no,yes\n")
    with pytest.raises(ValidationError, match="appear more than once"):
        import_results(small_campaign, dup)


def test_a_refused_energy_record_leaves_no_log_copy(tmp_path):
    import numpy as np
    import pandas as pd
    c = plan_campaign([PROTOCOLS / "velocity.yaml", PROTOCOLS / "energy.yaml"], ["a"], tmp_path / "c")
    t = np.linspace(0, 4, 401)
    pd.DataFrame({"time_s": t, "m.torque_nm": np.sin(t), "m.velocity_rad_s": np.cos(t)}).to_csv(tmp_path / "l.csv",
                                                                                                index=False)
    with pytest.raises(ValidationError, match="negative"):
        record_trial(c, "velocity-a-1mps-0mps-10s-r1", {"distance_m": "-7"}, log=tmp_path / "l.csv",
                     window_s=(0.5, 3.5))
    assert not (c.path / "logs").exists() or not any((c.path / "logs").iterdir())
    record_trial(c, "velocity-a-1mps-0mps-10s-r1", {"distance_m": "7"}, log=tmp_path / "l.csv", window_s=(0.5, 3.5))
    assert len(list((c.path / "logs").iterdir())) == 1


def test_force_never_replaces_a_campaign_with_records(small_campaign, small_push):
    record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no"})
    with pytest.raises(CampaignError, match="(?s)never deletes data.*1 recorded trial version"):
        plan_campaign([small_push], ["a"], small_campaign.path, force=True)
    assert load_records(small_campaign.path).status.eq("done").sum() == 1


def test_numeric_looking_controller_names_survive(tmp_path, small_push):
    c = plan_campaign([small_push], ["007", "NA"], tmp_path / "c")
    record_trial(c, "push-007-+x-79N-200ms-r1", {"fell": "no"})
    df = load_records(c.path)
    assert set(df.controller) == {"007", "NA"}
    assert df.set_index("trial_id").loc["push-007-+x-79N-200ms-r1", "status"] == "done"


def test_duplicate_trial_ids_are_refused(tmp_path):
    v2 = tmp_path / "v2.yaml"
    v2.write_text("test: velocity\nname: velocity2\n")
    with pytest.raises(ValidationError, match="plan the same trial"):
        plan_campaign([PROTOCOLS / "velocity.yaml", v2], ["a"], tmp_path / "c")
    close = tmp_path / "p.yaml"
    close.write_text("test: push\nforces: [{force_n: 100.001}, {force_n: 100.002}]\ndurations_ms: [200]\n")
    with pytest.raises(ValidationError, match="twice"):
        plan_campaign([close], ["a"], tmp_path / "d")
