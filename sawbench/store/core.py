"""The :class:`Store`: opening, appending records in one transaction, reading them back."""
from __future__ import annotations

import json
import os
import sqlite3
import uuid
from pathlib import Path
from typing import Callable, Iterable, Iterator

import pydantic

from ..errors import StoreBusy, StoreError
from ..trials.models import Record
from .current import CurrentTable, RecordState, compact
from .conflicts import DuplicateSubmission, RecordConflict, Submission, write_failed
from .identity import campaign_id_of, check_campaign, stored_campaign_id
from .logfiles import copy_log
from .opening import SnapshotReader, check_tables, foreign_log_warning, prepare_writer
from .schema import (CURRENT_SQL, FRAME_FIELDS, ORPHAN_PULLS_TABLE, SCHEMA, STORE_FILE, STORE_SCHEMA_VERSION,
                     SUBMISSIONS_TABLE, frame_values)

_ADAPTER = pydantic.TypeAdapter(Record)


class Store(CurrentTable):
    """Append-only store of trial records (use :meth:`create` / :meth:`open`)."""

    #: How long a writer waits for another writer's transaction before "store busy".
    busy_timeout_s: float = 10.0

    def __init__(self, conn, folder: Path, *, read_only: bool = False, campaign_id: str | None = None):
        self._conn = conn
        self.folder = folder
        self.read_only = read_only
        self.campaign_id = campaign_id  # the campaign this store belongs to, where known
        self._indexed = False  # whether the current table is whole and matches FRAME_FIELDS

    @property
    def path(self) -> Path:
        """The store's file."""
        return self.folder / STORE_FILE

    # -- opening -------------------------------------------------------------------
    @classmethod
    def create(cls, campaign_dir: str | Path, campaign_id: str | None = None) -> "Store":
        """Create an empty store in ``campaign_dir`` (the folder must exist) for the campaign ``campaign_id``."""
        folder = Path(campaign_dir)
        conn = cls._connect(folder / STORE_FILE)
        cls._configure(conn)
        with conn:
            conn.executescript(SCHEMA)
            meta = {"schema_version": str(STORE_SCHEMA_VERSION), "current_fields": json.dumps(FRAME_FIELDS),
                    "store_id": uuid.uuid4().hex}
            if campaign_id is not None:
                meta["campaign_id"] = str(campaign_id)
            conn.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", meta.items())
        store = cls(conn, folder, campaign_id=campaign_id)
        store._indexed = True
        return store

    @classmethod
    def open(cls, campaign_dir: str | Path, *, read_only: bool = False, campaign_id: str | None = None) -> "Store":
        """Open the store of an existing campaign.

        ``read_only``: for commands that only read (status, history, export, report):
        nothing is written and no file is created beside the store. ``campaign_id``: the
        campaign the caller loaded (default: the one ``campaign.yaml`` beside the store names);
        a store of another campaign is refused. Refuses a damaged store, or one of a newer
        schema, before anything is written to it; a log beside it that does not belong to it
        is never applied (see :mod:`sawbench.store.wal`).
        """
        folder = Path(campaign_dir)
        path = folder / STORE_FILE
        if not path.exists():
            raise StoreError(f"{path}: no record store here; is {folder} a campaign folder made by `sawbench plan`?")
        if not path.is_file():
            raise StoreError(f"{path}: not a file; the store is a SQLite file made by `sawbench plan`")
        expected = campaign_id if campaign_id is not None else campaign_id_of(folder)
        writable = os.access(path, os.W_OK) and os.access(folder, os.W_OK)
        if read_only or not writable:  # not writable (an archive, a read-only mount): read it without writing
            read_only = True
            conn = SnapshotReader(path, cls.busy_timeout_s)
            if conn.log.state == "foreign":
                foreign_log_warning(path, conn.log, None)
        else:
            prepare_writer(path)
            conn = cls._connect(path)
        try:
            tables = check_tables(path, conn)
            check_campaign(path, stored_campaign_id(conn), expected)
            if not read_only:
                read_only = not cls._configure(conn)
                if read_only:  # a folder or file that cannot be written (an archive): read it without writing
                    conn.close()
                    conn = SnapshotReader(path, cls.busy_timeout_s)
        except BaseException:
            conn.close()
            raise
        store = cls(conn, folder, read_only=read_only, campaign_id=expected)
        state = store._index_state(tables)
        store._indexed = state == "sound"
        if state == "damaged":
            store._damaged_index()
        if not store._indexed and not read_only:
            store._try_reindex()
        return store

    @classmethod
    def _connect(cls, path: Path) -> sqlite3.Connection:
        """A connection that has written nothing yet (see :meth:`_configure`)."""
        try:
            conn = sqlite3.connect(path, timeout=cls.busy_timeout_s, isolation_level=None)
            conn.execute(f"PRAGMA busy_timeout={int(cls.busy_timeout_s * 1000)}")
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{path}: cannot open the store ({exc})") from None
        return conn

    @classmethod
    def _configure(cls, conn: sqlite3.Connection) -> bool:
        """Write-ahead logging and full syncs for a writer; False when the store cannot be written."""
        try:
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=FULL")
        except sqlite3.OperationalError as exc:
            if "locked" in str(exc) or "busy" in str(exc):
                raise StoreBusy(f"store busy, retry ({exc})") from None
            return False
        return True

    def close(self) -> None:
        """Close the connection."""
        self._conn.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _damaged(self, seq: int | None, what: str) -> StoreError:
        where = ""
        if seq is not None:
            row = self._conn.execute("SELECT trial_id, version FROM records WHERE seq=?", (seq,)).fetchone()
            where = f" the record of {row[0]} version {row[1]}" if row else f" record {seq}"
        return StoreError(f"{self.path}: damaged store:{where} is {what}; the file was changed "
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
        except (TypeError, ValueError):
            raise self._damaged(seq, "not JSON") from None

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
        A record of another campaign than the store's is refused.
        """
        records = list(records)
        if self.read_only:
            raise StoreError(f"{self.path}: the store is read-only (the campaign folder or the file cannot be "
                             "written); nothing was stored")
        try:
            self._conn.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as exc:
            raise StoreBusy(f"{self.path}: store busy, retry ({exc})") from None
        try:
            self._claim(records)
            if not self._indexed:  # holding the write lock: bring it up to date
                self._reindex()
                self._indexed = True
            if submission_id is not None:
                self._conn.execute(SUBMISSIONS_TABLE)
                first = self.submission(submission_id)
                if first is not None:
                    raise DuplicateSubmission(first)
            if derive is not None:
                current = self.current_states()
                if not self._indexed:  # its rows were found damaged as they were read: rebuild it now
                    self._reindex()
                    self._indexed = True
                current.update({r.trial_id: RecordState.of(r) for r in records})
                records += derive(current)
            for rec in records:
                self._insert(rec, expected_version)
            if submission_id is not None and records:
                self._conn.execute("INSERT INTO submissions VALUES (?, ?, ?, ?)", (
                    submission_id, records[0].trial_id, records[0].version,
                    compact([[r.trial_id, r.version] for r in records])))
            self._conn.execute("COMMIT")
        except BaseException as exc:
            if self._conn.in_transaction:  # a full disk can end the transaction itself
                self._conn.execute("ROLLBACK")
            self._indexed = self._index_state() == "sound"
            if isinstance(exc, sqlite3.OperationalError):
                raise write_failed(self.path, exc) from None
            raise
        return records

    def _claim(self, records: list[Record]) -> None:
        """Inside the write transaction: refuse records of another campaign; an older store
        without its campaign id and store id gets them."""
        stored = stored_campaign_id(self._conn)
        for rec in records:
            check_campaign(self.path, stored or self.campaign_id, rec.campaign_id)
        own = stored or self.campaign_id or (records[0].campaign_id if records else None)
        if own is not None:
            self._conn.execute("INSERT OR IGNORE INTO meta VALUES ('campaign_id', ?)", (own,))
        self._conn.execute("INSERT OR IGNORE INTO meta VALUES ('store_id', ?)", (uuid.uuid4().hex,))
        # every write touches the page that names the store, so any log of it carries its store id
        self._conn.execute("INSERT OR REPLACE INTO meta VALUES ('writes', CAST(COALESCE((SELECT value FROM meta "
                           "WHERE key='writes'), 0) AS INTEGER) + 1)")

    def _insert(self, rec: Record, expected_version: dict[str, int] | None) -> None:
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
                           (rec.trial_id, cursor.lastrowid, compact(frame_values(json.loads(payload)))))

    def store_log(self, path: str | Path, files: list[Path] | None = None) -> tuple[str, str, bool]:
        """Copy a log into the campaign's ``logs/`` under its sha256 (see
        :func:`~sawbench.store.logfiles.copy_log`); (sha256, path relative to the campaign, whether new)."""
        if self.read_only:
            raise StoreError(f"{self.path}: the store is read-only; nothing was stored")
        return copy_log(self.folder, path, files)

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

    def all_versions(self) -> list[dict]:
        """Every stored version of every record as stored (JSON objects), in the order stored;
        a damaged payload is a :class:`StoreError` naming its record."""
        rows = self._conn.execute("SELECT payload, seq FROM records ORDER BY seq").fetchall()
        return [self._json(p, seq) for p, seq in rows]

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
        rows = self._conn.execute(CURRENT_SQL.format(cols="r.payload, r.seq")).fetchall()
        for payload, seq in rows:
            yield self._record(payload, seq)

    def recorded_ids(self) -> set[str]:
        """Ids of the trials that have a record (any version), without reading the records."""
        return {tid for (tid,) in self._conn.execute("SELECT DISTINCT trial_id FROM records")}

    def count(self) -> int:
        """Number of stored record versions (all versions)."""
        return int(self._conn.execute("SELECT COUNT(*) FROM records").fetchone()[0])

    def add_orphan_pull(self, trial_id: str, pull: dict, reason: str) -> int:
        """Keep a pull no record carries (``pull``: what the applicator reported, with its
        ``fired_at``); returns its id. Its own transaction, the table created on first use."""
        from datetime import datetime, timezone

        stored_at = datetime.now(timezone.utc).isoformat(timespec="milliseconds")
        try:
            self._conn.execute(ORPHAN_PULLS_TABLE)
            cur = self._conn.execute(
                "INSERT INTO orphan_pulls (trial_id, fired_at, stored_at, reason, pull) VALUES (?, ?, ?, ?, ?)",
                (trial_id, str(pull.get("fired_at") or stored_at), stored_at, reason, json.dumps(pull, sort_keys=True)))
        except sqlite3.OperationalError as exc:
            raise write_failed(self.path, exc) from None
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
