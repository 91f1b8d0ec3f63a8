"""What a write can run into: a repeated submission, a trial recorded meanwhile, a full or
read-only disk; each a :class:`~sawbench.errors.StoreError` that says nothing was stored."""
from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path
from typing import NamedTuple

from ..errors import StoreBusy, StoreError
from ..trials.models import Record


class Submission(NamedTuple):
    """What one identified submission stored: its trial and version, and every (trial id, version) it wrote."""

    submission_id: str
    trial_id: str
    version: int
    stored: list[tuple[str, int]]


class DuplicateSubmission(StoreError):
    """A submission id that was already stored: nothing more is stored; ``first`` is what it stored."""

    def __init__(self, first: Submission):
        self.first = first
        super().__init__(f"submission {first.submission_id} was already recorded "
                         f"(trial {first.trial_id}, version {first.version})")


class RecordConflict(StoreError):
    """The trial was recorded by someone else since the caller last looked."""

    def __init__(self, trial_id: str, expected: int, current: Record | None):
        self.trial_id, self.expected, self.current = trial_id, expected, current
        got = current.version if current else 0
        super().__init__(
            f"trial {trial_id} was recorded meanwhile (now at version {got}, expected {expected}); "
            "review the current record and correct it with a reason if needed")


def _nearly_full(path: Path) -> bool:
    """Whether the file system holding ``path`` has less than 1 MiB free (SQLite reports some
    writes that failed for want of space as "disk I/O error")."""
    try:
        return shutil.disk_usage(path.parent).free < 1 << 20
    except OSError:
        return False


def write_failed(path: Path, exc: sqlite3.OperationalError) -> StoreError:
    """The error for a write SQLite could not complete; the transaction was rolled back."""
    text = str(exc)
    if "locked" in text or "busy" in text:
        return StoreBusy(f"{path}: store busy, retry ({text}); nothing was stored")
    if "full" in text:
        return StoreError(f"{path}: the disk is full ({text}); nothing was stored, the records already there are "
                          "intact. Free some space and run the command again")
    if "disk I/O" in text and _nearly_full(path):
        return StoreError(f"{path}: the disk is full ({text}: less than 1 MiB is free); nothing was stored, the "
                          "records already there are intact. Free some space and run the command again")
    if "disk I/O" in text:
        return StoreError(f"{path}: cannot write the store: {text}. Is the disk full? Nothing was stored; "
                          "the records already there are intact. Free some space and run the command again")
    if "readonly" in text:
        return StoreError(f"{path}: the store is read-only ({text}); nothing was stored")
    return StoreError(f"{path}: cannot write the store ({text}); nothing was stored")
