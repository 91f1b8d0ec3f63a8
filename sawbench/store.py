"""The record store: an append-only SQLite file inside the campaign folder.

- WAL mode; every accepted entry (a record, or a record plus the trials its stop rule
  skips) is one transaction, so a crash loses nothing accepted and leaves nothing half
  written.
- Append-only: a correction is a new version of the trial's record; the latest version
  is current; the history stays readable.
- ``meta.schema_version`` guards against an older sawbench opening a newer store.
- The ``current`` table keeps, per trial, the fields of its current version that reports
  read (``FRAME_FIELDS``), written in the same transaction as the record, so a report reads
  one short row per trial instead of parsing every payload. It is derived data: the
  payloads stay the truth, and the table is rebuilt from them when a store of schema 1 or
  with another field list is opened (a read-only store is read from the payloads instead).
- Logs (energy) are copied into ``logs/`` under their sha256, so a report can be rebuilt
  from the folder alone.
- The ``submissions`` table maps the id a form submission carries to what it stored, in
  the same transaction, so a repeated submission (a retry, a double tap, a replayed
  offline queue) stores nothing more and can be answered as the first one was. It is
  created when first needed; a store without it reads as having no submissions.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import sqlite3
from pathlib import Path
from typing import Callable, Iterable, Iterator, NamedTuple

import pydantic

from .errors import StoreBusy, StoreError
from .trials.fields import OUTCOME_COLUMNS
from .trials.models import Record

STORE_FILE = "store.sqlite"
STORE_SCHEMA_VERSION = 2
#: Record fields (dotted paths into nested ones) kept per trial in the ``current`` table.
FRAME_FIELDS: list[str] = list(dict.fromkeys(
    ["trial_id", "source", "status", "version", "recorded_at", "operator", "notes", "robot", "test"]
    + OUTCOME_COLUMNS + ["log_file", "sim.robot_mass_kg"]))
_CURRENT_TABLE = "CREATE TABLE IF NOT EXISTS current (trial_id TEXT PRIMARY KEY, seq INTEGER NOT NULL, fields TEXT NOT NULL)"
_SUBMISSIONS_TABLE = ("CREATE TABLE IF NOT EXISTS submissions (submission_id TEXT PRIMARY KEY, "
                      "trial_id TEXT NOT NULL, version INTEGER NOT NULL, stored TEXT NOT NULL)")
#: Pushes the impulse applicator fired that no trial record carries (the trial was skipped, taken
#: again or not stored): kept with their time and the device's record, never discarded.
_ORPHAN_PULLS_TABLE = ("CREATE TABLE IF NOT EXISTS orphan_pulls (id INTEGER PRIMARY KEY AUTOINCREMENT, "
                       "trial_id TEXT NOT NULL, fired_at TEXT NOT NULL, stored_at TEXT NOT NULL, "
                       "reason TEXT NOT NULL, pull TEXT NOT NULL)")
_ADAPTER = pydantic.TypeAdapter(Record)
#: The current version of every trial, in the order the trials were first stored.
_CURRENT_SQL = ("SELECT {cols} FROM records r JOIN (SELECT trial_id, MAX(version) v FROM records GROUP BY trial_id) m"
                " ON r.trial_id = m.trial_id AND r.version = m.v ORDER BY r.seq")
_FIELD_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS records (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    trial_id TEXT NOT NULL,
    version INTEGER NOT NULL,
    status TEXT NOT NULL,
    recorded_at TEXT NOT NULL,
    payload TEXT NOT NULL,
    UNIQUE (trial_id, version)
);
CREATE INDEX IF NOT EXISTS records_trial ON records (trial_id, version);
""" + _CURRENT_TABLE + ";\n"


def frame_values(payload: dict, paths: list[str] = FRAME_FIELDS) -> list:
    """The values of ``paths`` in a record's JSON payload (None where absent)."""
    out = []
    for path in paths:
        v = payload
        for part in path.split("."):
            v = v.get(part) if isinstance(v, dict) else None
        out.append(v)
    return out


class RecordState(NamedTuple):
    """The part of a trial's current record the stop rule reads."""

    trial_id: str
    test: str
    status: str
    version: int
    fell: bool | None

    @classmethod
    def of(cls, rec: Record) -> "RecordState":
        """The state of a record."""
        return cls(rec.trial_id, rec.test, rec.status, rec.version, getattr(rec, "fell", None))


def _compact(values: list) -> str:
    return json.dumps(values, separators=(",", ":"))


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


def _write_failed(path: Path, exc: sqlite3.OperationalError) -> StoreError:
    """The error for a write SQLite could not complete; the transaction was rolled back."""
    text = str(exc)
    if "locked" in text or "busy" in text:
        return StoreBusy(f"{path}: store busy, retry ({text}); nothing was stored")
    if "full" in text or "disk I/O" in text:
        return StoreError(f"{path}: cannot write the store: {text}. Is the disk full? Nothing was stored; "
                          "the records already there are intact. Free some space and run the command again")
    if "readonly" in text:
        return StoreError(f"{path}: the store is read-only ({text}); nothing was stored")
    return StoreError(f"{path}: cannot write the store ({text}); nothing was stored")


def files_sha256(files: Iterable[Path]) -> str:
    """SHA-256 (hex) of the files' bytes in order; for a single file, the file's own hash."""
    h = hashlib.sha256()
    for f in files:
        with open(f, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 22), b""):
                h.update(chunk)
    return h.hexdigest()


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    return files_sha256([path])


def log_store_path(src: Path, digest: str) -> str:
    """Where a log with this content lives inside a campaign: ``logs/<sha256><suffixes>``."""
    return (Path("logs") / f"{digest}{''.join(src.suffixes[-2:])}").as_posix()


class Store:
    """Append-only store of trial records (use :meth:`create` / :meth:`open`)."""

    #: How long a writer waits for another writer's transaction before "store busy".
    busy_timeout_s: float = 10.0

    def __init__(self, conn: sqlite3.Connection, folder: Path):
        self._conn = conn
        self.folder = folder
        self._indexed = False  # whether the current table matches FRAME_FIELDS

    # -- opening -------------------------------------------------------------------
    @classmethod
    def create(cls, campaign_dir: str | Path) -> "Store":
        """Create an empty store in ``campaign_dir`` (the folder must exist)."""
        folder = Path(campaign_dir)
        conn = cls._connect(folder / STORE_FILE)
        with conn:
            conn.executescript(_SCHEMA)
            conn.execute("INSERT OR REPLACE INTO meta VALUES ('schema_version', ?)", (str(STORE_SCHEMA_VERSION),))
            conn.execute("INSERT OR REPLACE INTO meta VALUES ('current_fields', ?)", (json.dumps(FRAME_FIELDS),))
        store = cls(conn, folder)
        store._indexed = True
        return store

    @classmethod
    def open(cls, campaign_dir: str | Path) -> "Store":
        """Open the store of an existing campaign; refuses a newer schema."""
        folder = Path(campaign_dir)
        path = folder / STORE_FILE
        if not path.exists():
            raise StoreError(f"{path}: no record store here; is {folder} a campaign folder made by `sawbench plan`?")
        conn = cls._connect(path)
        try:
            row = conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{path}: not a sawbench store ({exc})") from None
        try:
            version = int(row[0]) if row else 0
        except (TypeError, ValueError):
            raise StoreError(f"{path}: damaged store: meta.schema_version is {row[0]!r}, expected a whole number; "
                             "the file was changed outside sawbench (restore it from a backup)") from None
        tables = {t for (t,) in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        missing = [t for t in ("meta", "records") if t not in tables]
        if missing and version >= 1:
            raise StoreError(f"{path}: damaged store: no {' or '.join(missing)} table; the file was changed "
                             "outside sawbench (restore it from a backup)")
        if version > STORE_SCHEMA_VERSION:
            raise StoreError(f"{path}: store schema version {version} is newer than this sawbench supports "
                             f"({STORE_SCHEMA_VERSION}); upgrade sawbench to read it")
        if version < 1:
            raise StoreError(f"{path}: store has no schema version; it was not made by sawbench")
        store = cls(conn, folder)
        store._indexed = store._index_is_current()
        if not store._indexed:
            store._try_reindex()
        return store

    # -- the current table ---------------------------------------------------------
    def _index_is_current(self) -> bool:
        try:
            row = self._conn.execute("SELECT value FROM meta WHERE key='current_fields'").fetchone()
        except sqlite3.DatabaseError:
            return False
        if row is None or row[0] != json.dumps(FRAME_FIELDS):
            return False
        return self._conn.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name='current'").fetchone() \
            is not None

    def _try_reindex(self) -> None:
        """Build the ``current`` table (a store of schema 1, or of another field list); skip if read-only or busy."""
        try:
            self._conn.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError:
            return  # busy or read-only: read from the payloads; the next writer rebuilds it
        try:
            self._reindex()
            self._conn.execute("COMMIT")
            self._indexed = True
        except sqlite3.OperationalError:
            self._conn.execute("ROLLBACK")

    def _reindex(self) -> None:
        """Rebuild the ``current`` table from the payloads (inside the caller's transaction)."""
        self._conn.execute(_CURRENT_TABLE)
        self._conn.execute("DELETE FROM current")
        rows = self._conn.execute(_CURRENT_SQL.format(cols="r.trial_id, r.seq, r.payload")).fetchall()
        self._conn.executemany("INSERT INTO current VALUES (?, ?, ?)",
                               ((tid, seq, _compact(frame_values(self._json(p, seq)))) for tid, seq, p in rows))
        self._conn.execute("INSERT OR REPLACE INTO meta VALUES ('current_fields', ?)", (json.dumps(FRAME_FIELDS),))
        self._conn.execute("INSERT OR REPLACE INTO meta VALUES ('schema_version', ?)", (str(STORE_SCHEMA_VERSION),))

    def _damaged(self, seq: int | None, what: str) -> StoreError:
        where = ""
        if seq is not None:
            row = self._conn.execute("SELECT trial_id, version FROM records WHERE seq=?", (seq,)).fetchone()
            where = f" the record of {row[0]} version {row[1]}" if row else f" record {seq}"
        return StoreError(f"{self.folder / STORE_FILE}: damaged store:{where} is {what}; the file was changed "
                          "outside sawbench (restore it from a backup)")

    def _json(self, payload: str, seq: int | None = None) -> dict:
        """A stored payload as a dict; a damaged one is a :class:`StoreError` naming the record."""
        try:
            data = json.loads(payload)
        except (TypeError, ValueError):
            raise self._damaged(seq, "not JSON") from None
        if not isinstance(data, dict):
            raise self._damaged(seq, "not a record")
        return data

    def _record(self, payload: str, seq: int | None = None) -> Record:
        """A stored payload as a validated record; a damaged one is a :class:`StoreError` naming the record."""
        try:
            return _ADAPTER.validate_json(payload)
        except pydantic.ValidationError as exc:
            raise self._damaged(seq, f"not a valid record ({exc.error_count()} problem(s), first: "
                                     f"{exc.errors()[0]['msg']})") from None

    @classmethod
    def _connect(cls, path: Path) -> sqlite3.Connection:
        conn = None
        try:
            conn = sqlite3.connect(path, timeout=cls.busy_timeout_s, isolation_level=None)
            conn.execute(f"PRAGMA busy_timeout={int(cls.busy_timeout_s * 1000)}")
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=FULL")
        except sqlite3.OperationalError as exc:
            if "locked" in str(exc) or "busy" in str(exc):
                raise StoreBusy(f"{path}: store busy, retry ({exc})") from None
            if conn is not None:
                conn.close()
            ro = cls._connect_read_only(path)
            if ro is not None:
                return ro
            raise StoreError(f"{path}: cannot open store: {exc}") from None
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{path}: not a sawbench store ({exc})") from None
        return conn

    @classmethod
    def _connect_read_only(cls, path: Path) -> sqlite3.Connection | None:
        """A connection for reading a store that cannot be written (an archived or read-only campaign).

        SQLite's write-ahead log needs a writable folder even to read; a store without
        pending log content is opened as immutable, one with it read-only (SQLite reads the
        log if its index file exists). None when the folder is writable after all.
        """
        if os.access(path.parent, os.W_OK) and os.access(path, os.W_OK):
            return None
        wal = path.with_name(path.name + "-wal")
        pending = wal.exists() and wal.stat().st_size > 0
        uri = path.resolve().as_uri() + ("?mode=ro" if pending else "?immutable=1")
        try:
            conn = sqlite3.connect(uri, uri=True, timeout=cls.busy_timeout_s, isolation_level=None)
            conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{path}: the campaign folder is read-only and the store has changes in {wal.name} "
                             f"that cannot be read without writing ({exc}); copy the campaign folder to a "
                             "writable place to read it") from None
        return conn

    def close(self) -> None:
        """Close the connection."""
        self._conn.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- writing -------------------------------------------------------------------
    def append(self, record: Record, expected_version: int | None = None) -> Record:
        """Append one record in its own transaction (see :meth:`append_many`)."""
        return self.append_many([record], expected_version={record.trial_id: expected_version}
                                if expected_version is not None else None)[0]

    def append_many(self, records: Iterable[Record], expected_version: dict[str, int] | None = None,
                    derive: Callable[[dict[str, Record]], list[Record]] | None = None,
                    submission_id: str | None = None) -> list[Record]:
        """Append records atomically: all are stored, or none.

        Each record's ``version`` must be one more than the trial's current version
        (1 for a first record). ``expected_version`` maps trial ids to the version the
        caller saw; a mismatch raises :class:`RecordConflict` and stores nothing.
        ``derive(current)`` is called inside the transaction with the :class:`RecordState`
        of every current record (the new ones included) and returns more records to store
        with them (the stop rule's ``not_run`` records), so no other writer can slip in
        between. ``submission_id``: the id of the submission these records come from; if it
        was stored before, :class:`DuplicateSubmission` is raised and nothing is stored.
        """
        records = list(records)
        try:
            self._conn.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as exc:
            raise StoreBusy(f"{self.folder / STORE_FILE}: store busy, retry ({exc})") from None
        try:
            if not self._indexed:  # holding the write lock: bring the current table up to date first
                self._reindex()
                self._indexed = True
            if submission_id is not None:
                self._conn.execute(_SUBMISSIONS_TABLE)
                first = self.submission(submission_id)
                if first is not None:
                    raise DuplicateSubmission(first)
            if derive is not None:
                current = self.current_states()
                current.update({r.trial_id: RecordState.of(r) for r in records})
                records += derive(current)
            for rec in records:
                cur = self._latest_version(rec.trial_id)
                if expected_version and rec.trial_id in expected_version and expected_version[rec.trial_id] != cur:
                    raise RecordConflict(rec.trial_id, expected_version[rec.trial_id], self.latest(rec.trial_id))
                if rec.version <= cur:  # another writer stored this trial since the caller read it
                    raise RecordConflict(rec.trial_id, rec.version - 1, self.latest(rec.trial_id))
                if rec.version != cur + 1:
                    raise StoreError(f"trial {rec.trial_id}: record version {rec.version} does not follow "
                                     f"the current version {cur}")
                payload = rec.model_dump_json()
                cursor = self._conn.execute(
                    "INSERT INTO records (trial_id, version, status, recorded_at, payload) VALUES (?,?,?,?,?)",
                    (rec.trial_id, rec.version, rec.status, rec.recorded_at.isoformat(), payload))
                self._conn.execute("INSERT OR REPLACE INTO current VALUES (?, ?, ?)",
                                   (rec.trial_id, cursor.lastrowid, _compact(frame_values(json.loads(payload)))))
            if submission_id is not None and records:
                self._conn.execute("INSERT INTO submissions VALUES (?, ?, ?, ?)", (
                    submission_id, records[0].trial_id, records[0].version,
                    _compact([[r.trial_id, r.version] for r in records])))
            self._conn.execute("COMMIT")
        except BaseException as exc:
            if self._conn.in_transaction:  # a full disk can end the transaction itself
                self._conn.execute("ROLLBACK")
            self._indexed = self._index_is_current()
            if isinstance(exc, sqlite3.OperationalError):
                raise _write_failed(self.folder / STORE_FILE, exc) from None
            raise
        return records

    def store_log(self, path: str | Path, files: list[Path] | None = None) -> tuple[str, str, bool]:
        """Copy a log into ``logs/`` under its sha256.

        ``path`` is a file, or a folder whose log is ``files`` (in order; e.g. a roadrunner
        log's ``logdata_part<k>.pkl`` parts): those are copied into ``logs/<sha256>/`` and
        the digest is over their bytes in that order. Returns (sha256, path relative to the
        campaign, whether the copy is new).
        """
        src = Path(path)
        parts = list(files) if files is not None else ([] if src.is_dir() else [src])
        if not parts:
            raise StoreError(f"{src}: a folder log needs the list of its files")
        digest = files_sha256(parts)
        rel = log_store_path(src, digest)
        dest = self.folder / rel
        if dest.exists():
            return digest, rel, False
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = dest.with_name(dest.name + ".part")
        if src.is_dir():
            tmp.mkdir(exist_ok=True)
            for f in parts:
                shutil.copyfile(f, tmp / Path(f).name)
        else:
            shutil.copyfile(src, tmp)
        tmp.replace(dest)
        return digest, rel, True

    # -- reading -------------------------------------------------------------------
    def _latest_version(self, trial_id: str) -> int:
        row = self._conn.execute("SELECT MAX(version) FROM records WHERE trial_id=?", (trial_id,)).fetchone()
        return int(row[0] or 0)

    def latest(self, trial_id: str) -> Record | None:
        """The current record of a trial, or None."""
        row = self._conn.execute("SELECT payload, seq FROM records WHERE trial_id=? ORDER BY version DESC LIMIT 1",
                                 (trial_id,)).fetchone()
        return self._record(row[0], row[1]) if row else None

    def history(self, trial_id: str) -> list[Record]:
        """Every version of a trial's record, oldest first."""
        rows = self._conn.execute("SELECT payload, seq FROM records WHERE trial_id=? ORDER BY version", (trial_id,))
        return [self._record(p, seq) for p, seq in rows.fetchall()]

    def submission(self, submission_id: str) -> Submission | None:
        """What the submission ``submission_id`` stored, or None if it stored nothing (or is unknown)."""
        try:
            row = self._conn.execute("SELECT trial_id, version, stored FROM submissions WHERE submission_id=?",
                                     (submission_id,)).fetchone()
        except sqlite3.OperationalError as exc:
            if "no such table" in str(exc):
                return None
            raise
        if row is None:
            return None
        return Submission(submission_id, row[0], int(row[1]), [(t, int(v)) for t, v in json.loads(row[2])])

    def current(self) -> dict[str, Record]:
        """The current record of every recorded trial, keyed by trial id."""
        return {r.trial_id: r for r in self.iter_current()}

    def iter_current(self) -> Iterator[Record]:
        """Iterate over current records (latest version per trial)."""
        rows = self._conn.execute(
            "SELECT payload, seq FROM records r WHERE version = (SELECT MAX(version) FROM records "
            "WHERE trial_id=r.trial_id) ORDER BY seq").fetchall()
        for payload, seq in rows:
            yield self._record(payload, seq)

    def current_fields(self, fields: Iterable[str]) -> list[tuple]:
        """Selected fields of every current record, as tuples in ``fields`` order (oldest first).

        A field is a record attribute (``"fell"``) or a dotted path into a nested one
        (``"sim.robot_mass_kg"``); absent fields are None. SQLite extracts the values, so
        no payload is parsed in Python: the fast path for reports. JSON booleans come back
        as 1 and 0; nested objects and arrays as JSON text.
        """
        fields = list(fields)
        for f in fields:
            if not _FIELD_PATH.fullmatch(f):
                raise ValueError(f"not a record field path: {f!r}")
        cols = ", ".join("json_extract(r.payload, ?)" for _ in fields) or "NULL"
        rows = self._conn.execute(_CURRENT_SQL.format(cols=cols), [f"$.{f}" for f in fields])
        return rows.fetchall()

    def current_rows(self) -> list[list]:
        """``FRAME_FIELDS`` of every trial's current record, as lists in that order (oldest first).

        Read from the ``current`` table (one short JSON row per trial, parsed in one call);
        a store whose table could not be brought up to date (read-only) is read from the
        payloads instead, with the same result.
        """
        if self._indexed:
            texts = self._conn.execute("SELECT fields FROM current ORDER BY seq").fetchall()
            return json.loads("[" + ",".join(t for (t,) in texts) + "]")
        rows = self._conn.execute(_CURRENT_SQL.format(cols="r.payload, r.seq")).fetchall()
        return [frame_values(self._json(p, seq)) for p, seq in rows]

    def current_states(self) -> dict[str, "RecordState"]:
        """Trial id -> (test, status, version, fell) of every current record: what the stop rule needs."""
        i = {f: FRAME_FIELDS.index(f) for f in ("trial_id", "test", "status", "version", "fell")}
        return {r[i["trial_id"]]: RecordState(r[i["trial_id"]], r[i["test"]], r[i["status"]], r[i["version"]],
                                              r[i["fell"]]) for r in self.current_rows()}

    def recorded_ids(self) -> set[str]:
        """Ids of the trials that have a record (any version), without reading the records."""
        return {tid for (tid,) in self._conn.execute("SELECT DISTINCT trial_id FROM records")}

    def count(self) -> int:
        """Number of stored record versions (all versions)."""
        return int(self._conn.execute("SELECT COUNT(*) FROM records").fetchone()[0])

    def add_orphan_pull(self, trial_id: str, pull: dict, reason: str) -> int:
        """Keep a pull no record carries (``pull``: what the applicator reported, with its
        ``fired_at``); returns its id. Its own transaction, created on first use."""
        from datetime import datetime, timezone

        stored_at = datetime.now(timezone.utc).isoformat(timespec="milliseconds")
        try:
            self._conn.execute(_ORPHAN_PULLS_TABLE)
            cur = self._conn.execute(
                "INSERT INTO orphan_pulls (trial_id, fired_at, stored_at, reason, pull) VALUES (?, ?, ?, ?, ?)",
                (trial_id, str(pull.get("fired_at") or stored_at), stored_at, reason, json.dumps(pull, sort_keys=True)))
        except sqlite3.OperationalError as exc:
            raise _write_failed(self.folder / STORE_FILE, exc) from None
        return int(cur.lastrowid)

    def orphan_pulls(self) -> list[dict]:
        """Every kept orphan pull, oldest first: id, trial_id, fired_at, stored_at, reason, pull."""
        try:
            rows = self._conn.execute("SELECT id, trial_id, fired_at, stored_at, reason, pull FROM orphan_pulls "
                                      "ORDER BY id").fetchall()
        except sqlite3.OperationalError as exc:
            if "no such table" in str(exc):
                return []
            raise
        return [{"id": i, "trial_id": t, "fired_at": f, "stored_at": s, "reason": r, "pull": json.loads(p)}
                for i, t, f, s, r, p in rows]
