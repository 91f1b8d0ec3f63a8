"""Set-ups of the hostile-input corpus that a line of YAML cannot describe (``setup: NAME`` in
``cases.yaml``), and the checks of what a command wrote. Each set-up takes the case's campaign
folder and its scratch folder."""
from __future__ import annotations

import csv
import shutil
import sqlite3
from pathlib import Path

from sawbench.campaign import load_campaign, plan_campaign
from sawbench.records.api import record_trial

OTHER_PUSH = "test: push\nname: push\ndirections: ['+x']\nforces: [{force_n: 79}]\ndurations_ms: [200]\n" \
             "trials_per_condition: 2\n"


def _pending_log(folder: Path, trial_id: str, values: dict) -> bytes:
    """Record a trial in ``folder``'s campaign and return the store's log as a process that was
    killed right after the write would have left it (the log not yet copied into the store)."""
    camp = load_campaign(folder)
    conn = sqlite3.connect(folder / "store.sqlite", isolation_level=None)
    try:
        conn.execute("PRAGMA wal_autocheckpoint=0")
        conn.execute("SELECT COUNT(*) FROM records").fetchone()  # holds the log open: no checkpoint at close
        record_trial(camp, trial_id, values)
        return (folder / "store.sqlite-wal").read_bytes()
    finally:
        conn.close()


def foreign_wal(campaign: Path, work: Path) -> None:
    """Beside the store, the pending log of another campaign's store (same layout, other records)."""
    other = plan_campaign([_write(work / "other.yaml", OTHER_PUSH)], ["a"], work / "other", seed=5)
    record_trial(other, "push-a-+x-79N-200ms-r1", {"fell": "no", "notes": "the other campaign"})
    (campaign / "store.sqlite-wal").write_bytes(_pending_log(other.path, "push-a-+x-79N-200ms-r2",
                                                             {"status": "aborted"}))


def backup_beside_wal(campaign: Path, work: Path) -> None:
    """A backup of the store restored beside the log of the store's later state (two records
    older: the pages the log does not hold are the backup's, not the ones it was written on)."""
    backup = work / "backup.sqlite"
    shutil.copyfile(campaign / "store.sqlite", backup)
    camp = load_campaign(campaign)
    for tid in ("push-a-+x-79N-400ms-r1", "push-a-+x-79N-400ms-r2"):
        record_trial(camp, tid, {"fell": "no", "notes": "x" * 3000})
    log = _pending_log(campaign, "push-b-+x-79N-200ms-r1", {"fell": "no", "notes": "y" * 3000})
    shutil.copyfile(backup, campaign / "store.sqlite")
    (campaign / "store.sqlite-wal").write_bytes(log)


def crashed_writer(campaign: Path, work: Path) -> None:
    """The store as a writer killed right after its commit leaves it: a third record in the log only."""
    before = (campaign / "store.sqlite").read_bytes()  # the store file the log is written on
    log = _pending_log(campaign, "push-a-+x-79N-400ms-r1", {"fell": "no"})
    (campaign / "store.sqlite").write_bytes(before)
    (campaign / "store.sqlite-wal").write_bytes(log)


def linked_store(campaign: Path, work: Path) -> None:
    """The campaign's store.sqlite replaced by a link to another campaign's store."""
    other = plan_campaign([_write(work / "other.yaml", OTHER_PUSH)], ["a"], work / "other", seed=5)
    (campaign / "store.sqlite").unlink()
    (campaign / "store.sqlite").symlink_to(other.path / "store.sqlite")


def serve_secrets(campaign: Path, work: Path) -> None:
    """The campaign's serve secrets file, as ``sawbench serve`` leaves it."""
    (campaign / ".sawbench-serve.json").write_text('{"token": "0123456789abcdef0123456789abcdef"}\n')


def filled_results(campaign: Path, work: Path) -> None:
    """A second campaign of plan's alone (no records), its results.csv filled in by hand."""
    other = plan_campaign([_write(work / "other.yaml", OTHER_PUSH)], ["a"], work / "c2", seed=5)
    path = other.path / "results.csv"
    rows = list(csv.DictReader(path.open(encoding="utf-8", newline="")))
    rows[0].update(fell="no", steps_taken="2")
    rows[1].update(fell="yes", notes="rope slack")
    with path.open("w", encoding="utf-8", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def foreign_database(campaign: Path, work: Path) -> None:
    """store.sqlite replaced by another program's SQLite database (rollback journal, no sawbench tables)."""
    (campaign / "store.sqlite").unlink()
    conn = sqlite3.connect(campaign / "store.sqlite")
    with conn:
        conn.execute("CREATE TABLE photos (name TEXT, taken TEXT)")
        conn.execute("INSERT INTO photos VALUES ('rig.jpg', '2026-12-01')")
    conn.close()


def edit_lines(path: Path, op: str, a: int, b: int | None = None) -> None:
    """Edit a file's lines (1-based): ``delete`` line a, ``duplicate`` it, ``swap`` lines a and b."""
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    if op == "delete":
        del lines[a - 1]
    elif op == "duplicate":
        lines.insert(a, lines[a - 1])
    elif op == "swap":
        lines[a - 1], lines[b - 1] = lines[b - 1], lines[a - 1]
    else:
        raise ValueError(op)
    path.write_text("".join(lines), encoding="utf-8")


def csv_shape(path: Path, rows: int, columns: int) -> str | None:
    """Why the CSV file at ``path`` does not read back as ``rows`` rows of ``columns`` cells (None if it does)."""
    with path.open(encoding="utf-8", newline="") as fh:
        table = list(csv.reader(fh))
    widths = {len(r) for r in table}
    if len(table) != rows + 1 or widths != {columns}:
        return f"the CSV reads back as {len(table) - 1} rows of {sorted(widths)} cells, not {rows} of {columns}"
    return None


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path
