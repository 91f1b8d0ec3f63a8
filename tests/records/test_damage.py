"""Damaged, full and read-only stores; corrections; permissions: clear errors, nothing lost.

The full-disk and read-only cases use a real small tmpfs (mounted for the test, skipped
where the machine does not allow mounting).
"""
from __future__ import annotations

import os
import re
import shutil
import sqlite3
import stat
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

from sawbench.campaign import load_campaign, plan_campaign
from sawbench.errors import StoreError
from sawbench.records import Store, record_trial
from sawbench.records.api import Entry, prepare_entry
from sawbench.store import RecordConflict


def _trials(campaign):
    return [t.trial_id for t in campaign.schedule]


@pytest.mark.parametrize("sql, message", [
    ("UPDATE records SET payload = 'not json' WHERE version = 1", "damaged store: the record of .* version 1 is not"),
    ("UPDATE records SET payload = '[1, 2]' WHERE version = 1", "is not a valid record"),
])
def test_a_damaged_payload_is_named_not_a_traceback(small_campaign, sql, message):
    tid = _trials(small_campaign)[0]
    record_trial(small_campaign, tid, {"fell": "no"})
    with sqlite3.connect(small_campaign.path / "store.sqlite") as db:
        db.execute(sql)
    with Store.open(small_campaign.path) as store:
        with pytest.raises(StoreError, match=message):
            store.history(tid)
        with pytest.raises(StoreError, match="restore it from a backup"):
            store.latest(tid)
        assert len(store.current_rows()) == 1  # the copy in the current table still reads


@pytest.mark.parametrize("sql, message", [
    ("UPDATE meta SET value = 'abc' WHERE key = 'schema_version'", "meta.schema_version is 'abc', expected a whole"),
    ("DROP TABLE records", "damaged store: no records table"),
    ("DROP TABLE meta", "not a sawbench store"),
])
def test_a_damaged_store_is_refused_at_open(small_campaign, sql, message):
    with sqlite3.connect(small_campaign.path / "store.sqlite") as db:
        db.execute(sql)
    with pytest.raises(StoreError, match=message):
        Store.open(small_campaign.path)


def test_a_dropped_current_table_is_rebuilt(small_campaign):
    tid = _trials(small_campaign)[0]
    record_trial(small_campaign, tid, {"fell": "yes"})
    with sqlite3.connect(small_campaign.path / "store.sqlite") as db:
        db.execute("DROP TABLE current")
    with Store.open(small_campaign.path) as store:
        states = store.current_states()
    assert states[tid].fell is True


def test_the_loser_of_a_race_reads_that_someone_recorded_meanwhile(small_campaign):
    tid = _trials(small_campaign)[0]
    first = prepare_entry(small_campaign, Entry(tid, {"fell": "no"}), None)
    second = prepare_entry(small_campaign, Entry(tid, {"fell": "yes"}), None)  # both saw no record yet
    with Store.open(small_campaign.path) as a, Store.open(small_campaign.path) as b:
        a.append(first)
        with pytest.raises(RecordConflict, match=re.escape(f"trial {tid} was recorded meanwhile (now at version 1")):
            b.append(second)
        assert b.latest(tid).fell is False and b.count() == 1


def test_a_correction_keeps_the_notes_and_operator_it_does_not_replace(small_campaign):
    tid = _trials(small_campaign)[0]
    record_trial(small_campaign, tid, {"fell": "no", "notes": "rope slipped once"}, operator="ana")
    record_trial(small_campaign, tid, {"fell": "yes"}, reason="re-watched the video")
    record_trial(small_campaign, tid, {"fell": "yes", "notes": "checked twice"}, operator="ben", reason="notes")
    with Store.open(small_campaign.path) as store:
        v1, v2, v3 = store.history(tid)
    assert (v1.notes, v1.operator) == ("rope slipped once", "ana")
    assert (v2.notes, v2.operator, v2.fell) == ("rope slipped once", "ana", True)
    assert (v3.notes, v3.operator) == ("checked twice", "ben")


def test_a_planned_campaign_folder_has_the_usual_permissions(tmp_path, small_push):
    old = os.umask(0o022)
    try:
        c = plan_campaign([small_push], ["a"], tmp_path / "c")
    finally:
        os.umask(old)
    assert stat.S_IMODE(c.path.stat().st_mode) == 0o755  # not mkdtemp's 0700


@pytest.fixture
def tmpfs():
    """A fresh 8 MiB tmpfs, unmounted afterwards (skip where mounting is not allowed)."""
    where = Path(f"/tmp/sawbench-tmpfs-{uuid.uuid4().hex[:8]}")
    where.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(where)], capture_output=True)
    if r.returncode != 0:
        where.rmdir()
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")
    yield where
    subprocess.run(["umount", "-l", str(where)], check=False)
    shutil.rmtree(where, ignore_errors=True)


def _sawbench(*args):
    return subprocess.run([sys.executable, "-m", "sawbench.cli.main", *map(str, args)], capture_output=True,
                          text=True, env=dict(os.environ, COLUMNS="200"))


def test_a_full_disk_during_import_stores_nothing_and_says_so(tmpfs, small_push, tmp_path):
    camp = plan_campaign([small_push], ["a", "b"], tmpfs / "c")
    first = _trials(camp)[0]
    record_trial(camp, first, {"fell": "no"})
    rows = ["trial_id,fell,notes"] + [f"{t},no,{'x' * 3000}" for t in _trials(camp)[1:]]
    csv = tmp_path / "filled.csv"
    csv.write_text("\n".join(rows) + "\n")
    free = shutil.disk_usage(tmpfs).free
    (tmpfs / "filler").write_bytes(b"\0" * (free - 48 * 1024))  # leave 48 KiB: far less than the import needs
    r = _sawbench("record", camp.path, "--import", csv)
    assert r.returncode == 2, r.stderr
    assert "the disk is full" in r.stderr and "nothing was stored" in r.stderr and "Traceback" not in r.stderr
    (tmpfs / "filler").unlink()
    with Store.open(camp.path) as store:
        assert store.count() == 1 and store.latest(first).fell is False
    with sqlite3.connect(camp.path / "store.sqlite") as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    r = _sawbench("record", camp.path, "--import", csv)  # space again: the same import now succeeds
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_a_read_only_campaign_can_be_read_but_not_written(tmpfs, small_push, tmp_path):
    camp = plan_campaign([small_push], ["a", "b"], tmpfs / "c")
    ids = _trials(camp)
    record_trial(camp, ids[0], {"fell": "no"})
    record_trial(camp, ids[1], {"fell": "yes"})  # and the stop rule's not_run for the condition's third trial
    with Store.open(camp.path) as store:
        stored = store.count()
    subprocess.run(["mount", "-o", "remount,ro", str(tmpfs)], check=True)
    assert not os.access(camp.path, os.W_OK)
    r = _sawbench("status", camp.path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    r = _sawbench("history", camp.path, ids[1])
    assert r.returncode == 0 and ('"fell": true' in r.stdout or 'fell=yes' in r.stdout), r.stdout + r.stderr
    r = _sawbench("export", camp.path, "--out", tmp_path / "x.csv")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "x.csv").read_text().count("\n") == 1 + len(ids)
    r = _sawbench("report", camp.path, "--out", tmp_path / "rep")
    assert r.returncode == 0, r.stderr
    r = _sawbench("record", camp.path, "--trial", ids[-1], "--set", "fell=no")
    assert r.returncode == 2 and "read-only" in r.stderr and "nothing was stored" in r.stderr
    camp = load_campaign(camp.path)
    with Store.open(camp.path) as store:
        assert store.count() == stored == 3
