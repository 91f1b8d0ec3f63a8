"""The store's ``current`` table: derived from the payloads, kept in the record's transaction,
rebuilt for an older store, and bypassed for a read-only one."""
from __future__ import annotations

import json
import os
import shutil
import sqlite3
import stat

import pytest

from sawbench.records import import_results, load_records, record_trial
from sawbench.store import FRAME_FIELDS, STORE_FILE, Store, frame_values

TRIALS = ["push-a-+x-79N-200ms-r1", "push-a-+x-79N-200ms-r2", "push-a-+x-79N-400ms-r1"]


def _from_payloads(folder) -> list[list]:
    """FRAME_FIELDS of each trial's latest version, straight from the records table (a second method)."""
    con = sqlite3.connect(folder / STORE_FILE)
    latest = {}
    for tid, version, seq, payload in con.execute("SELECT trial_id, version, seq, payload FROM records"):
        if tid not in latest or version > latest[tid][0]:
            latest[tid] = (version, seq, payload)
    con.close()
    return [frame_values(json.loads(p)) for _, _, p in sorted(latest.values(), key=lambda v: v[1])]


@pytest.fixture
def recorded(small_campaign):
    record_trial(small_campaign, TRIALS[0], {"fell": "no", "steps_taken": "1", "notes": "ok"})
    record_trial(small_campaign, TRIALS[1], {"fell": "yes"})  # the stop rule: r3 not run
    record_trial(small_campaign, TRIALS[1], {"fell": "no"}, reason="the video shows it stood")
    return small_campaign


def test_the_table_equals_the_payloads_after_records_corrections_and_stop_rule(recorded):
    with Store.open(recorded.path) as st:
        assert st._indexed
        rows = st.current_rows()
    assert rows == _from_payloads(recorded.path)
    by_id = {r[0]: dict(zip(FRAME_FIELDS, r)) for r in rows}
    assert by_id[TRIALS[1]]["fell"] is False and by_id[TRIALS[1]]["version"] == 2  # the correction is current
    # the fall that skipped r3 was corrected: its not_run is withdrawn (a pending version), r3 is to run
    assert by_id["push-a-+x-79N-200ms-r3"]["status"] == "pending" and by_id["push-a-+x-79N-200ms-r3"]["version"] == 2


def _as_schema_1(folder):
    con = sqlite3.connect(folder / STORE_FILE)
    with con:
        con.execute("DROP TABLE current")
        con.execute("DELETE FROM meta WHERE key='current_fields'")
        con.execute("UPDATE meta SET value='1' WHERE key='schema_version'")
    con.close()


def test_a_schema_1_store_is_upgraded_on_open_with_the_same_frame(recorded):
    before = load_records(recorded.path)
    _as_schema_1(recorded.path)
    with Store.open(recorded.path) as st:
        assert st._indexed and st.current_rows() == _from_payloads(recorded.path)
    con = sqlite3.connect(recorded.path / STORE_FILE)
    assert con.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone() == ("2",)
    con.close()
    assert load_records(recorded.path).equals(before)


def test_another_field_list_is_rebuilt(recorded):
    con = sqlite3.connect(recorded.path / STORE_FILE)
    with con:
        con.execute("UPDATE meta SET value=? WHERE key='current_fields'", (json.dumps(["trial_id"]),))
        con.execute("UPDATE current SET fields='[\"stale\"]'")
    con.close()
    with Store.open(recorded.path) as st:
        assert st.current_rows() == _from_payloads(recorded.path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes read-only files anyway")
def test_a_read_only_store_is_read_from_the_payloads(recorded, tmp_path):
    _as_schema_1(recorded.path)
    archive = tmp_path / "archive"
    shutil.copytree(recorded.path, archive)
    for p in [archive, *archive.rglob("*")]:
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    try:
        with Store.open(archive) as st:
            assert not st._indexed and st.current_rows() == _from_payloads(archive)
    finally:
        for p in [archive, *archive.rglob("*")]:
            p.chmod(p.stat().st_mode | stat.S_IWUSR)


def test_a_store_opened_while_busy_reads_the_payloads_and_the_next_writer_rebuilds(recorded):
    _as_schema_1(recorded.path)
    blocker = sqlite3.connect(recorded.path / STORE_FILE, isolation_level=None)
    blocker.execute("BEGIN IMMEDIATE")  # another writer holds the lock
    Store.busy_timeout_s, saved = 0.2, Store.busy_timeout_s
    try:
        with Store.open(recorded.path) as st:
            assert not st._indexed and st.current_rows() == _from_payloads(recorded.path)
    finally:
        Store.busy_timeout_s = saved
        blocker.execute("ROLLBACK")
        blocker.close()
    record_trial(recorded, TRIALS[2], {"fell": "no"})  # the write brings the table up to date first
    with Store.open(recorded.path) as st:
        assert st._indexed and st.current_rows() == _from_payloads(recorded.path)


def test_an_import_of_many_rows_keeps_the_table_whole(small_campaign, tmp_path):
    ids = [t.trial_id for t in small_campaign.schedule]
    filled = tmp_path / "r.csv"
    filled.write_text("trial_id,fell\n" + "".join(f"{tid},no\n" for tid in ids))
    import_results(small_campaign, filled)
    with Store.open(small_campaign.path) as st:
        rows = st.current_rows()
    assert [r[0] for r in rows] == ids and rows == _from_payloads(small_campaign.path)
