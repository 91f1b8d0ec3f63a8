"""``plan --force``: a planned campaign is replaced only when nothing in it is anyone's data.

``--force`` replaces the folder whole, so it refuses, naming every file in the way, when the
folder holds anything ``plan`` would not write again:

- records in the store (even in a pending ``store.sqlite-wal``, or the log itself: a program
  has the store open, or ended without closing it);
- a ``results.csv`` with any cell filled in beyond the template (outcomes typed but not yet
  imported);
- a file ``plan`` wrote whose bytes changed since (the sha256 in ``.sawbench-plan``);
- a file or folder ``plan`` did not write (a lab's notes, a moved-aside log, serve's token).
"""
from __future__ import annotations

import csv
from pathlib import Path

from ..errors import CampaignError, SawbenchError
from ..outputs import changed_files, foreign_files, listing
from ..store import STORE_FILE, Store

#: The columns of results.csv the template fills in; any other filled cell is a user's.
TEMPLATE_COLUMNS = ("trial_id", "test", "controller", "condition_id", "repeat")


def filled_rows(path: Path) -> list[str]:
    """``line N (trial)`` of every row of a results.csv with a cell filled beyond the template."""
    out = []
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            reader = csv.DictReader(fh)
            for row in reader:
                if any((v or "").strip() for k, v in row.items() if k not in TEMPLATE_COLUMNS) or None in row:
                    out.append(f"line {reader.line_num} ({(row.get('trial_id') or '').strip()})")
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        return [f"unreadable ({exc})"]
    return out


def _store_reasons(folder: Path) -> list[str]:
    wal = folder / (STORE_FILE + "-wal")
    if wal.is_file() and wal.stat().st_size > 0:
        return [f"{wal.name} holds changes not yet written into the store (a program has it open, or ended without "
                "closing it); they may be records"]
    if not (folder / STORE_FILE).exists():
        return []
    try:
        with Store.open(folder, read_only=True) as store:
            n = store.count()
    except SawbenchError as exc:
        return [f"its store cannot be read ({exc}); it may hold records"]
    return [f"it holds {n} recorded trial version(s)"] if n else []


def replace_reasons(folder: Path) -> list[str]:
    """Why ``plan --force`` may not replace the campaign ``folder`` (empty: nothing there is data)."""
    reasons = _store_reasons(folder)
    results = folder / "results.csv"
    filled = filled_rows(results) if results.is_file() else []
    if filled:
        reasons.append(f"results.csv has {len(filled)} filled row(s) (typed by hand, perhaps not yet imported): "
                       f"{listing(filled, 5)}")
    changed = [f for f in changed_files(folder) if f != "results.csv" or not filled]
    if changed:
        reasons.append(f"file(s) changed since they were planned: {listing(changed)}")
    foreign = foreign_files(folder)
    if foreign:
        reasons.append(f"files that `sawbench plan` did not write: {listing(foreign)}")
    return reasons


def refuse_replacing(folder: Path) -> None:
    """Raise :class:`CampaignError` naming what ``plan --force`` would delete, if anything."""
    reasons = replace_reasons(folder)
    if reasons:
        raise CampaignError(f"{folder}: --force never deletes data, and this campaign holds some:\n"
                            + "\n".join(f"  - {r}" for r in reasons)
                            + "\nImport or move them first, or plan into a new folder (or archive this one "
                              "and remove it yourself)")
