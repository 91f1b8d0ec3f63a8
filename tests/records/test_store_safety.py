"""Opening a store never harms it: a foreign or mismatched log is never applied, a store of
another campaign is refused, damaged tables are named, and read-only commands leave the
campaign folder byte-identical (no journal switch, no index rebuild, no ``-wal``/``-shm``)."""
from __future__ import annotations

import hashlib
import shutil
import sqlite3
import warnings
from pathlib import Path

import pytest

from hostile import setups
from sawbench.campaign import load_campaign, plan_campaign
from sawbench.cli.main import main
from sawbench.errors import SawbenchWarning, StoreError
from sawbench.records import Store, load_records, record_trial
from sawbench.store.wal import check_log, locked_by_a_process


def _tree(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` (hidden ones too) and the sha256 of its bytes."""
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _rows(store: Path) -> list[tuple]:
    """The records in the store file alone (independently of sawbench: SQLite, immutable)."""
    conn = sqlite3.connect(store.resolve().as_uri() + "?mode=ro&immutable=1", uri=True)
    try:
        return conn.execute("SELECT seq, trial_id, version, payload FROM records ORDER BY seq").fetchall()
    finally:
        conn.close()


def _sql(folder: Path, script: str) -> None:
    """Change the store by hand, as a user with the sqlite3 shell would (and close it again: a
    connection left open keeps its log, and reading the files in this process would drop its locks)."""
    conn = sqlite3.connect(folder / "store.sqlite")
    try:
        conn.executescript(script)
        conn.commit()
    finally:
        conn.close()


@pytest.fixture
def recorded(small_campaign):
    record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no", "notes": "first"})
    record_trial(small_campaign, "push-a-+x-79N-200ms-r2", {"fell": "no"})
    return small_campaign


def test_a_foreign_log_is_never_applied_by_a_reader_and_moved_aside_by_a_writer(recorded, tmp_path):
    setups.foreign_wal(recorded.path, tmp_path)
    store = recorded.path / "store.sqlite"
    before = _rows(store)
    assert check_log(store).state == "foreign"
    with pytest.warns(SawbenchWarning, match="does not belong to this store.*ignored, never applied"):
        df = load_records(recorded.path)
    assert set(df.loc[df.status == "done", "trial_id"]) == {"push-a-+x-79N-200ms-r1", "push-a-+x-79N-200ms-r2"}
    assert (recorded.path / "store.sqlite-wal").exists() and _rows(store) == before
    with pytest.warns(SawbenchWarning, match="moved aside to store.sqlite-wal.foreign-"):
        record_trial(recorded, "push-a-+x-79N-400ms-r1", {"fell": "no"})
    assert not (recorded.path / "store.sqlite-wal").exists()
    kept = list(recorded.path.glob("store.sqlite-wal.foreign-*"))
    assert len(kept) == 1 and kept[0].stat().st_size > 0  # nothing deleted
    after = _rows(store)
    assert after[:2] == before and [r[1] for r in after[2:]] == ["push-a-+x-79N-400ms-r1"]
    assert "the other campaign" not in repr(after)


def test_a_backup_restored_beside_the_later_log_is_not_mixed_with_it(recorded, tmp_path):
    setups.backup_beside_wal(recorded.path, tmp_path)
    before = _rows(recorded.path / "store.sqlite")
    assert len(before) == 2 and check_log(recorded.path / "store.sqlite").state == "foreign"
    with pytest.warns(SawbenchWarning, match="moved aside"):
        record_trial(recorded, "push-b-+x-79N-400ms-r1", {"fell": "no"})
    conn = sqlite3.connect(recorded.path / "store.sqlite")
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()
    assert _rows(recorded.path / "store.sqlite")[:2] == before


def test_the_log_of_a_crashed_writer_belongs_and_its_record_is_kept(recorded, tmp_path):
    setups.crashed_writer(recorded.path, tmp_path)
    assert len(_rows(recorded.path / "store.sqlite")) == 2  # the third record is in the log only
    assert check_log(recorded.path / "store.sqlite").state == "belongs"
    tree = _tree(recorded.path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SawbenchWarning)
        df = load_records(recorded.path)  # read from a checked copy: nothing beside the store is touched
    assert (df.status == "done").sum() == 3 and _tree(recorded.path) == tree
    record_trial(recorded, "push-b-+x-79N-200ms-r1", {"fell": "no"})
    assert [r[1] for r in _rows(recorded.path / "store.sqlite")][2:] == ["push-a-+x-79N-400ms-r1",
                                                                         "push-b-+x-79N-200ms-r1"]


def test_a_log_in_use_by_an_open_connection_is_left_alone(recorded):
    store = recorded.path / "store.sqlite"
    holder = sqlite3.connect(store, isolation_level=None)
    try:
        holder.execute("PRAGMA wal_autocheckpoint=0")
        holder.execute("SELECT COUNT(*) FROM records").fetchone()
        record_trial(recorded, "push-a-+x-79N-400ms-r1", {"fell": "no"})  # its frames stay in the log
        assert locked_by_a_process(store.with_name("store.sqlite-shm")) is True
        assert check_log(store).state == "live"
        assert (load_records(recorded.path).status == "done").sum() == 3
    finally:
        holder.close()
    assert locked_by_a_process(store.with_name("store.sqlite-shm"), store) is False


def test_a_store_of_another_campaign_is_refused_for_reading_and_writing(recorded, tmp_path):
    setups.linked_store(recorded.path, tmp_path)
    other_rows = _rows(tmp_path / "other" / "store.sqlite")
    with pytest.raises(StoreError, match="this store belongs to campaign .* not to campaign "
                                         f"{recorded.campaign_id}.*is a link to"):
        record_trial(recorded, "push-a-+x-79N-400ms-r1", {"fell": "no"})
    with pytest.raises(StoreError, match="copied or linked from another campaign folder"):
        load_records(recorded.path)
    assert _rows(tmp_path / "other" / "store.sqlite") == other_rows


def test_a_copied_store_of_an_older_sawbench_is_refused_by_its_records(recorded, tmp_path):
    other = plan_campaign([setups._write(tmp_path / "o.yaml", setups.OTHER_PUSH)], ["a"], tmp_path / "o")
    record_trial(other, "push-a-+x-79N-200ms-r1", {"fell": "no"})
    _sql(other.path, "DELETE FROM meta WHERE key IN ('campaign_id', 'store_id')")  # as an older sawbench made it
    shutil.copyfile(other.path / "store.sqlite", recorded.path / "store.sqlite")
    with pytest.raises(StoreError, match=f"belongs to campaign {other.campaign_id}"):
        Store.open(recorded.path)


def test_a_new_store_names_its_campaign_and_itself(small_campaign):
    conn = sqlite3.connect(small_campaign.path / "store.sqlite")
    meta = dict(conn.execute("SELECT key, value FROM meta"))
    conn.close()
    assert meta["campaign_id"] == small_campaign.campaign_id and len(meta["store_id"]) == 32


@pytest.mark.parametrize("sql, message", [
    ("ALTER TABLE records DROP COLUMN payload", "the records table has no payload column"),
    ("ALTER TABLE meta RENAME COLUMN value TO v", "the meta table has no value column"),
])
def test_a_damaged_table_is_named_and_nothing_is_written(recorded, sql, message):
    _sql(recorded.path, sql)
    tree = _tree(recorded.path)
    for read_only in (True, False):
        with pytest.raises(StoreError, match=message):
            Store.open(recorded.path, read_only=read_only)
    assert _tree(recorded.path) == tree


@pytest.mark.parametrize("sql", ["UPDATE current SET fields = 'garbage'", "UPDATE current SET fields = '[1, 2]'",
                                 "DELETE FROM current WHERE rowid = 1",
                                 "DROP TABLE current; CREATE TABLE current (a, b)"])
def test_a_damaged_current_table_is_read_around_and_rebuilt_by_the_next_writer(recorded, sql):
    expected = load_records(recorded.path)
    _sql(recorded.path, sql)
    tree = _tree(recorded.path)
    with pytest.warns(SawbenchWarning, match="current table .* is damaged; the records were read instead"):
        assert load_records(recorded.path).equals(expected)
    assert _tree(recorded.path) == tree  # a reader repairs nothing
    with pytest.warns(SawbenchWarning, match="the table is rebuilt from them"):
        record_trial(recorded, "push-a-+x-79N-400ms-r1", {"fell": "yes"})
    with Store.open(recorded.path, read_only=True) as st:
        assert st._indexed and len(st.current_rows()) == 3 + 2  # and the stop rule's not_run records


def test_a_database_of_another_program_is_refused_and_left_byte_identical(small_campaign, tmp_path):
    setups.foreign_database(small_campaign.path, tmp_path)
    before = (small_campaign.path / "store.sqlite").read_bytes()
    with pytest.raises(StoreError, match="not a sawbench store"):
        record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no"})
    assert (small_campaign.path / "store.sqlite").read_bytes() == before  # its journal mode was never switched
    assert not (small_campaign.path / "store.sqlite-wal").exists()


def test_a_reader_reads_again_when_a_writer_changes_the_file_under_it(recorded, monkeypatch):
    import sawbench.store.opening as opening

    with Store.open(recorded.path, read_only=True) as st:
        assert st.count() == 2
        calls = {"n": 0}
        real = opening._stamp

        def changing(db):  # a writer checkpoints between the query and the check of the file
            calls["n"] += 1
            if calls["n"] == 1:
                record_trial(recorded, "push-a-+x-79N-400ms-r1", {"fell": "no"})
            return real(db)

        monkeypatch.setattr(opening, "_stamp", changing)
        assert st.count() == 3  # the first answer (2) was read while the file changed: read again


READ_ONLY_COMMANDS = [["status"], ["history", "push-a-+x-79N-200ms-r1"], ["history", "push-a-+x-79N-200ms-r1", "--json"],
                      ["export", "--out", "{tmp}/x.csv"], ["export", "--format", "parquet", "--out", "{tmp}/x.parquet"],
                      ["export", "--all-versions", "--format", "jsonl", "--out", "{tmp}/v.jsonl"]]


@pytest.mark.parametrize("command, state", [(c, s) for s in ("closed", "crashed writer", "schema 1")
                                            for c in READ_ONLY_COMMANDS]
                         + [(["report", "--out", "{tmp}/rep"], s) for s in ("closed", "crashed writer")])
def test_read_only_commands_leave_the_campaign_byte_identical(recorded, tmp_path, command, state, capsys):
    if state == "crashed writer":
        setups.crashed_writer(recorded.path, tmp_path)
    elif state == "schema 1":  # an index a writer would rebuild: a reader must not
        _sql(recorded.path, "DROP TABLE current; UPDATE meta SET value='1' WHERE key='schema_version'")
    before = _tree(recorded.path)
    assert not any(name.startswith("store.sqlite-shm") for name in before)
    args = [command[0], str(recorded.path)] + [a.replace("{tmp}", str(tmp_path)) for a in command[1:]]
    main(args)
    assert _tree(recorded.path) == before
