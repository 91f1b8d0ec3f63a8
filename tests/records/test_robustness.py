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
    order = [r["trial_id"] for r in sorted(small_campaign.schedule, key=lambda r: r["order"])]
    assert accepted == order[:4]


def _big_import_csv(campaign, path):
    rows = [{"trial_id": r["trial_id"], "fell": "no"} for r in campaign.schedule]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["trial_id", "fell"])
        w.writeheader()
        w.writerows(rows)
    return len(rows)


@pytest.mark.parametrize("delay_s", [0.6, 1.0, 1.4])
def test_kill_during_import_is_all_or_nothing(tmp_path, delay_s):
    campaign = plan_campaign([PROTOCOLS / "push.yaml"], ["a", "b"], tmp_path / "c")
    n = _big_import_csv(campaign, tmp_path / "r.csv")
    proc = subprocess.Popen([PY, "-m", "sawbench.cli.main", "record", str(campaign.path), "--import",
                             str(tmp_path / "r.csv")], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(delay_s)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert _integrity(campaign.path) in (0, n)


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
    a = [r["trial_id"] for r in campaign.schedule if r["controller"] == "a"][:60]
    b = [r["trial_id"] for r in campaign.schedule if r["controller"] == "b"][:60]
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
