"""Durability: kill -9 mid-session or mid-import, concurrent writers, busy store."""
from __future__ import annotations

import csv
import os
import re
import queue
import signal
import sqlite3
import subprocess
import sys
import threading
import time

import pytest

from paths import PROTOCOLS
from sawbench.campaign import plan_campaign
from sawbench.errors import StoreBusy
from sawbench.records import Store, load_records, record_trial

PY = sys.executable


def _integrity(path):
    with sqlite3.connect(path / "store.sqlite") as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        return db.execute("SELECT COUNT(*) FROM records").fetchone()[0]


def test_kill_during_interactive_session_loses_nothing_accepted(small_campaign):
    proc = subprocess.Popen([PY, "-m", "sawbench.cli.main", "record", str(small_campaign.path)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env={**os.environ, "COLUMNS": "200", "PYTHONUNBUFFERED": "1"}, text=True, bufsize=1)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    accepted = []
    # Answer: fell=no, steps blank, notes blank -> one trial per 3 answers.
    for _ in range(4):
        for answer in ("no", "", "checked"):
            proc.stdin.write(answer + "\n")
            proc.stdin.flush()
        deadline = time.time() + 30
        while time.time() < deadline:
            try:
                line = lines.get(timeout=1)
            except queue.Empty:
                continue
            found = re.search(r"recorded (push-\S+)", line)
            if found:
                accepted.append(found.group(1))
                break
    proc.stdin.write("n")  # half an answer: the fifth trial is in progress
    proc.stdin.flush()
    time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(accepted) == 4
    assert _integrity(small_campaign.path) == 4
    df = load_records(small_campaign.path)
    done = df[df.status == "done"]
    assert sorted(done.trial_id) == sorted(accepted)
    assert set(done.notes) == {"checked"}
    # the next pending trial in schedule order is the fifth, and a new session resumes there
    order = [r.trial_id for r in sorted(small_campaign.schedule, key=lambda r: r.order)]
    assert accepted == order[:4]


def _import_csv(trial_ids, path):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["trial_id", "fell"])
        w.writeheader()
        w.writerows({"trial_id": t, "fell": "no"} for t in trial_ids)
    return path


#: Runs ``sawbench record DIR --import CSV`` with the store's connection wrapped so that,
#: inside the write transaction, it writes a marker file and blocks until it is killed:
#: after the first INSERT of a record (``first``), after half of them (``half``), or with
#: every INSERT done and the COMMIT not yet sent (``commit``).
_PAUSED_IMPORT = """
import sys, time
from pathlib import Path
import sawbench.store as store_module

marker, stage, n = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
pause_after = {"first": 1, "half": n // 2}.get(stage)


def pause(inserts):
    part = marker.with_name(marker.name + ".part")
    part.write_text(str(inserts))
    part.replace(marker)   # the parent sees the marker only once its content is complete
    time.sleep(3600)


class PausingConnection:
    def __init__(self, conn):
        self._conn, self.inserts = conn, 0

    def execute(self, sql, *args):
        if stage == "commit" and sql.strip().upper() == "COMMIT" and self.inserts:
            pause(self.inserts)
        result = self._conn.execute(sql, *args)
        if sql.lstrip().upper().startswith("INSERT INTO RECORDS"):
            self.inserts += 1
            if self.inserts == pause_after:
                pause(self.inserts)
        return result

    def __getattr__(self, name):
        return getattr(self._conn, name)


connect = store_module.Store._connect.__func__
store_module.Store._connect = classmethod(lambda cls, path: PausingConnection(connect(cls, path)))
from sawbench.cli.main import main
main(sys.argv[4:])
"""


def _stored_ids(path):
    with sqlite3.connect(path / "store.sqlite") as db:
        return [t for (t,) in db.execute("SELECT trial_id FROM records")]


@pytest.mark.parametrize("stage", ["first", "half", "commit"])
def test_kill_during_import_is_all_or_nothing(small_campaign, tmp_path, stage):
    folder = small_campaign.path
    ids = [t.trial_id for t in sorted(small_campaign.schedule, key=lambda t: t.order)]
    kept, imported = ids[0], ids[1:]
    subprocess.run([PY, "-m", "sawbench.cli.main", "record", str(folder), "--trial", kept, "--set", "fell=false"],
                   check=True, capture_output=True)
    csv_path = _import_csv(imported, tmp_path / "r.csv")
    marker = tmp_path / "inside-the-write"
    proc = subprocess.Popen([PY, "-c", _PAUSED_IMPORT, str(marker), stage, str(len(imported)),
                             "record", str(folder), "--import", str(csv_path)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120   # a safety net only: the kill waits for the marker
        while not marker.exists():
            assert proc.poll() is None, f"the import ended before its write: {proc.stderr.read()}"
            assert time.monotonic() < deadline, "the import never reached its write transaction"
            time.sleep(0.02)
        inserted = int(marker.read_text())
    finally:
        proc.kill()
        proc.wait()
    # The kill landed inside the transaction, with rows inserted and not committed.
    assert inserted == {"first": 1, "half": len(imported) // 2, "commit": len(imported)}[stage]
    assert _integrity(folder) == 1
    assert _stored_ids(folder) == [kept]        # none of the import's rows; the earlier record intact
    # The same import, run again, stores every row.
    done = subprocess.run([PY, "-m", "sawbench.cli.main", "record", str(folder), "--import", str(csv_path)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert _integrity(folder) == len(ids)
    assert sorted(_stored_ids(folder)) == sorted(ids)


_WRITER = """
import sys
import threading
from sawbench.campaign import load_campaign
from sawbench.records import record_trial
c = load_campaign(sys.argv[1])
for tid in sys.argv[2:]:
    record_trial(c, tid, {"fell": "no"})
print("ok")
"""


def test_two_writers_at_once_both_succeed(tmp_path):
    campaign = plan_campaign([PROTOCOLS / "push.yaml"], ["a", "b"], tmp_path / "c")
    a = [r.trial_id for r in campaign.schedule if r.controller == "a"][:60]
    b = [r.trial_id for r in campaign.schedule if r.controller == "b"][:60]
    procs = [subprocess.Popen([PY, "-c", _WRITER, str(campaign.path), *ids], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for ids in (a, b)]
    outs = [p.communicate(timeout=120) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err
        assert out.strip() == "ok"
    assert _integrity(campaign.path) == 120
    assert set(load_records(campaign.path).query("status == 'done'").trial_id) == set(a) | set(b)


def test_busy_store_gives_a_clear_retry_error(small_campaign, monkeypatch):
    monkeypatch.setattr(Store, "busy_timeout_s", 0.2)
    holder = sqlite3.connect(small_campaign.path / "store.sqlite", isolation_level=None)
    holder.execute("BEGIN IMMEDIATE")
    try:
        with pytest.raises(StoreBusy, match="store busy, retry"):
            record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no"})
    finally:
        holder.execute("ROLLBACK")
        holder.close()
    assert _integrity(small_campaign.path) == 0
    record_trial(small_campaign, "push-a-+x-79N-200ms-r1", {"fell": "no"})
    assert _integrity(small_campaign.path) == 1
