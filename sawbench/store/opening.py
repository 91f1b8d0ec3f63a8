"""Opening a store without harming it.

- The log beside the store is checked first (:mod:`sawbench.store.wal`): a log that does
  not belong is never applied. A writer moves it aside (renamed, nothing deleted); a
  reader ignores it. Both say so (a :class:`~sawbench.errors.SawbenchWarning`).
- The tables are checked through a connection that has not written anything yet, so a
  damaged or foreign database is refused before SQLite switches its journal mode or
  rebuilds an index in it.
- A reader (:class:`SnapshotReader`) writes nothing and creates no file beside the store:
  with no pending log it reads the file as immutable (no locks, no ``-wal``/``-shm``) and
  re-reads a query if the file changed under it (a writer's checkpoint); a log in use by
  a running process is read in place, read-only; a pending log left by a process that
  ended is read from the checked copy.
"""
from __future__ import annotations

import os
import shutil
import sqlite3
import warnings
from pathlib import Path

from ..errors import SawbenchWarning, StoreBusy, StoreError
from .schema import META_COLUMNS, RECORD_COLUMNS, STORE_SCHEMA_VERSION
from .wal import LogCheck, check_log, move_aside, wal_path

#: How often a reader re-reads a query whose file changed under it before "store busy".
MAX_REREADS = 20


class Rows(list):
    """The rows of one query, already read (``fetchone``/``fetchall``/iteration, like a cursor)."""

    def fetchone(self):
        """The first row, or None."""
        return self[0] if self else None

    def fetchall(self) -> list:
        """Every row."""
        return list(self)


def _stamp(db: Path) -> tuple:
    """What changes when a writer touches the store: the file's identity, size and time, and its log."""
    st = os.stat(db)
    wal = wal_path(db)
    return st.st_ino, st.st_size, st.st_mtime_ns, wal.exists()


def _uri(db: Path, query: str) -> str:
    return db.resolve().as_uri() + query


class SnapshotReader:
    """A connection for reading only; see the module docstring. Quacks like the part of a
    ``sqlite3.Connection`` the store uses (``execute``, ``close``, ``in_transaction``)."""

    in_transaction = False

    def __init__(self, db: Path, timeout_s: float):
        self.db, self.timeout_s = db, timeout_s
        self._conn: sqlite3.Connection | None = None
        self._copy: Path | None = None
        self._stamp: tuple | None = None
        self.log = self._connect()

    def _connect(self) -> LogCheck:
        log = check_log(self.db, keep_copy=True)
        try:
            if log.state == "belongs" and log.copy is not None:
                self._copy = log.copy
                self._conn = sqlite3.connect(log.copy / self.db.name, timeout=self.timeout_s, isolation_level=None)
            elif log.state in ("live", "unchecked"):
                self._conn = sqlite3.connect(_uri(self.db, "?mode=ro"), uri=True, timeout=self.timeout_s,
                                             isolation_level=None)
            else:  # no pending log, or one that does not belong: the file alone, without locks
                self._stamp = _stamp(self.db)
                self._conn = sqlite3.connect(_uri(self.db, "?immutable=1"), uri=True, isolation_level=None)
            self._conn.execute(f"PRAGMA busy_timeout={int(self.timeout_s * 1000)}")
        except sqlite3.DatabaseError as exc:
            self.close()
            raise StoreError(f"{self.db}: cannot read the store ({exc})") from None
        return log

    def execute(self, sql: str, params=()) -> Rows:
        """Run one query and read all its rows; re-read if the file changed meanwhile."""
        for _ in range(MAX_REREADS):
            if self._conn is None:
                self.log = self._connect()
            try:
                rows = Rows(self._conn.execute(sql, params).fetchall())
                error = None
            except sqlite3.DatabaseError as exc:
                rows, error = None, exc
            if self._stamp is None or self._stamp == _stamp(self.db):
                if error is not None:
                    raise error
                return rows
            self._release()  # a writer changed the file while it was read: read it again as it is now
        raise StoreBusy(f"{self.db}: the store kept changing while it was read; retry")

    def _release(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._copy is not None:
            shutil.rmtree(self._copy, ignore_errors=True)
            self._copy = None
        self._stamp = None

    def close(self) -> None:
        """Close the connection (and remove the checked copy of a pending log)."""
        self._release()


def foreign_log_warning(db: Path, log: LogCheck, moved: Path | None) -> None:
    """Tell the user about a log beside the store that did not belong to it."""
    if moved is not None:
        text = (f"{wal_path(db)} did not belong to this store (or applying it would have damaged it): "
                f"{log.problem}. It was moved aside to {moved.name}, never applied; the store's records are as "
                "they were")
    else:
        text = (f"{wal_path(db)} does not belong to this store (or applying it would damage it): {log.problem}. "
                "It was ignored, never applied (the next command that records moves it aside)")
    warnings.warn(text, SawbenchWarning, stacklevel=4)


def prepare_writer(db: Path) -> None:
    """Before a writer connects: move a log that does not belong to the store aside."""
    log = check_log(db)
    if log.state == "foreign":
        foreign_log_warning(db, log, move_aside(db))


def table_columns(conn) -> dict[str, list[str]]:
    """The columns of every table of the store."""
    names = [t for (t,) in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")]
    return {t: [row[1] for row in conn.execute(f"PRAGMA table_info(\"{t.replace(chr(34), '')}\")")] for t in names}


def check_tables(path: Path, conn) -> dict[str, list[str]]:
    """The store's tables (name -> columns) after checking that the store is sawbench's and whole:
    :class:`StoreError` naming what is wrong otherwise (nothing is written)."""
    try:
        tables = table_columns(conn)
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{path}: not a sawbench store ({exc})") from None
    if "meta" not in tables:
        raise StoreError(f"{path}: not a sawbench store (no meta table)")
    missing = [c for c in META_COLUMNS if c not in tables["meta"]]
    if missing:
        raise StoreError(f"{path}: damaged store: the meta table has no {', '.join(missing)} column; the file was "
                         "changed outside sawbench (restore it from a backup)")
    try:
        row = conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{path}: damaged store: the meta table cannot be read ({exc})") from None
    try:
        version = int(row[0]) if row else 0
    except (TypeError, ValueError):
        raise StoreError(f"{path}: damaged store: meta.schema_version is {row[0]!r}, expected a whole number; "
                         "the file was changed outside sawbench (restore it from a backup)") from None
    if version > STORE_SCHEMA_VERSION:
        raise StoreError(f"{path}: store schema version {version} is newer than this sawbench supports "
                         f"({STORE_SCHEMA_VERSION}); upgrade sawbench to read it")
    if version < 1:
        raise StoreError(f"{path}: store has no schema version; it was not made by sawbench")
    if "records" not in tables:
        raise StoreError(f"{path}: damaged store: no records table; the file was changed outside sawbench "
                         "(restore it from a backup)")
    missing = [c for c in RECORD_COLUMNS if c not in tables["records"]]
    if missing:
        raise StoreError(f"{path}: damaged store: the records table has no {', '.join(missing)} column; the file "
                         "was changed outside sawbench (restore it from a backup)")
    return tables
