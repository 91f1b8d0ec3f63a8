"""A store's write-ahead log (``store.sqlite-wal``): does it belong to the store?

SQLite replays whatever ``-wal`` file lies beside a database when it opens it, and the
first writer to close then copies it into the database (a checkpoint). A log left by a
process that ended without closing the store (a crash, ``kill -9``) belongs to the store
and may hold accepted records. A log copied from another store, or left beside a store
restored from a backup, does not: replaying it writes another database's pages over this
one, and the records are gone. Nothing in a SQLite database names its log, so SQLite
cannot tell the two apart; :func:`check_log` does, before the store is opened for real:

- no log, or an empty one, or one SQLite would ignore (no valid header): nothing pending;
- a log a running process has open (SQLite's locks on ``-shm``, read from ``/proc/locks``)
  is that process's and is left alone;
- otherwise the database and its log are copied to a temporary folder and opened there.
  The log belongs to the store when the copy passes SQLite's ``quick_check``, its ``meta``
  names the same store, and it holds every record of the database file alone, unchanged
  (the store only ever appends).
"""
from __future__ import annotations

import os
import shutil
import sqlite3
import struct
import tempfile
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

#: The two magic numbers a WAL header starts with (big-endian or little-endian checksums).
WAL_MAGIC = (0x377F0682, 0x377F0683)
WAL_HEADER_BYTES = 32
#: Meta keys that name a store: two logs that disagree on one of them are different stores.
IDENTITY_KEYS = ("store_id", "campaign_id", "schema_version")


def wal_path(db: Path) -> Path:
    """The write-ahead log beside the database ``db``."""
    return db.with_name(db.name + "-wal")


def shm_path(db: Path) -> Path:
    """The log's index beside the database ``db``."""
    return db.with_name(db.name + "-shm")


@dataclass
class LogCheck:
    """What :func:`check_log` found.

    ``state``: ``"none"`` (nothing pending), ``"live"`` (a running process has the log open),
    ``"belongs"``, ``"foreign"`` (``problem`` says why) or ``"unchecked"`` (it could not be
    checked: ``problem`` says why; treated as SQLite would). ``copy``: with ``keep_copy``, the
    checked copy of the database with the log applied (a folder to remove when done).
    """

    state: str
    problem: str = ""
    copy: Path | None = None


def _page_size(header: bytes) -> int:
    """The page size a SQLite database header (its first 100 bytes) states."""
    size = struct.unpack(">H", header[16:18])[0]
    return 65536 if size == 1 else size


def _header_pages(db: Path) -> tuple[int | None, int | None]:
    """(page size of the database file, page size its log's header states); None when absent or invalid."""
    with open(db, "rb") as fh:
        head = fh.read(100)
    db_page = _page_size(head) if len(head) == 100 and head.startswith(b"SQLite format 3\x00") else None
    with open(wal_path(db), "rb") as fh:
        wal = fh.read(WAL_HEADER_BYTES)
    if len(wal) < WAL_HEADER_BYTES:
        return db_page, None
    magic, _version, page = struct.unpack(">III", wal[:12])
    return db_page, (page if magic in WAL_MAGIC else None)


def locked_by_a_process(*files: Path) -> bool | None:
    """Whether any process (this one included) holds a lock on one of ``files``; None when
    it cannot be told (no ``/proc/locks``). Reads the kernel's lock table: opening the
    files themselves would drop this process's own SQLite locks on them."""
    ids = set()
    for f in files:
        try:
            st = os.stat(f)
        except OSError:
            continue
        ids.add((os.major(st.st_dev), os.minor(st.st_dev), st.st_ino))
    if not ids:
        return False
    try:
        with open("/proc/locks", encoding="ascii", errors="replace") as fh:
            table = fh.read()
    except OSError:
        return None
    for line in table.splitlines():
        parts = line.split()
        # "1: POSIX  ADVISORY  READ 11246 fe:00:2147185 128 128" ("->" marks a waiting lock)
        fields = [p for p in parts if p != "->"]
        if len(fields) < 6:
            continue
        try:
            major, minor, inode = fields[5].split(":")
            key = (int(major, 16), int(minor, 16), int(inode))
        except ValueError:
            continue
        if key in ids:
            return True
    return False


def _rows(conn: sqlite3.Connection):
    return conn.execute("SELECT seq, trial_id, version, payload FROM records ORDER BY seq")


def _identity(conn: sqlite3.Connection) -> dict[str, str]:
    tables = {t for (t,) in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if "meta" not in tables:
        return {}
    return {k: v for k, v in conn.execute("SELECT key, value FROM meta") if k in IDENTITY_KEYS}


def _compare(db: Path, copy: Path) -> str:
    """Why the log applied in ``copy`` does not continue the database file ``db`` ('' when it does)."""
    base = sqlite3.connect(db.resolve().as_uri() + "?immutable=1", uri=True)
    view = sqlite3.connect(copy)
    try:
        check = view.execute("PRAGMA quick_check").fetchone()
        if check is None or check[0] != "ok":
            return f"with the log applied the database is damaged ({check[0] if check else 'no answer'})"
        mine, theirs = _identity(base), _identity(view)
        differ = [k for k in IDENTITY_KEYS if k in mine and theirs.get(k) != mine[k]]
        if differ:
            k = differ[0]
            return f"the log is of another store (its {k} is {theirs.get(k)!r}, the store's {mine[k]!r})"
        base_tables = {t for (t,) in base.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if "records" not in base_tables:
            return ""
        view_tables = {t for (t,) in view.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if "records" not in view_tables:
            return "with the log applied the records table is gone"
        later = _rows(view)
        for row in _rows(base):
            other = later.fetchone()
            if other != row:
                what = f"record {row[0]} ({row[1]} version {row[2]})"
                return (f"with the log applied {what} is missing" if other is None
                        else f"with the log applied {what} is changed or gone")
        return ""
    except sqlite3.DatabaseError as exc:
        return f"with the log applied the database cannot be read ({exc})"
    finally:
        base.close()
        view.close()


def check_log(db: Path, keep_copy: bool = False) -> LogCheck:
    """Whether the log beside the store database ``db`` belongs to it (see the module docstring).

    Nothing beside ``db`` is written or changed. With ``keep_copy``, a log that belongs is
    returned applied to a copy of the database (``LogCheck.copy``, a folder the caller
    removes), so that a read-only command can read it without writing beside the store.
    """
    wal = wal_path(db)
    try:
        if not wal.is_file() or wal.stat().st_size < WAL_HEADER_BYTES or not db.is_file():
            return LogCheck("none")
        live = locked_by_a_process(shm_path(db), db)
        if live:
            return LogCheck("live")
        if live is None:
            return LogCheck("unchecked", "this system does not show which files are in use")
        db_page, wal_page = _header_pages(db)
    except OSError as exc:
        return LogCheck("unchecked", f"cannot read it ({exc.strerror or exc})")
    if wal_page is None:
        return LogCheck("none")  # no valid header: SQLite ignores the file and starts a new log over it
    if db_page is not None and db_page != wal_page and db.stat().st_size > 0:
        return LogCheck("foreign", f"its pages are {wal_page} bytes, the store's {db_page}")
    folder = None
    try:
        folder = Path(tempfile.mkdtemp(prefix="sawbench-log-check-"))
        copy = folder / db.name
        shutil.copyfile(db, copy)
        shutil.copyfile(wal, wal_path(copy))
        problem = _compare(db, copy)
    except OSError as exc:
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)
        return LogCheck("unchecked", f"cannot copy it to check it ({exc.strerror or exc})")
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    if problem or not keep_copy:
        shutil.rmtree(folder, ignore_errors=True)
        return LogCheck("foreign", problem) if problem else LogCheck("belongs")
    return LogCheck("belongs", copy=folder)


def move_aside(db: Path) -> Path:
    """Rename the log (and its index) beside ``db`` to ``<name>-wal.foreign-<UTC time>``;
    returns the new name of the log. Nothing is deleted."""
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
    target = wal_path(db).with_name(f"{wal_path(db).name}.foreign-{stamp}")
    os.replace(wal_path(db), target)
    shm = shm_path(db)
    if shm.exists():
        os.replace(shm, shm.with_name(f"{shm.name}.foreign-{stamp}"))
    return target
