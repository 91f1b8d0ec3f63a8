"""The ``current`` table: per trial, the fields of its current version that reports read.

Derived data, written in the record's transaction: the payloads stay the truth. A table
that is missing, of schema 1 or of another field list is rebuilt from them by a writer
without a word; a damaged one (wrong columns, rows that are not JSON lists of the field
list's length, a row count or last sequence number that does not match the records) is
rebuilt too, with a warning, and a reader reads the payloads instead.
"""
from __future__ import annotations

import json
import re
import sqlite3
import warnings
from typing import Iterable, NamedTuple

from ..errors import SawbenchWarning, StoreError
from ..trials.models import Record
from .opening import check_tables
from .schema import CURRENT_COLUMNS, CURRENT_SQL, CURRENT_TABLE, FRAME_FIELDS, STORE_SCHEMA_VERSION, frame_values

_FIELD_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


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


def compact(values: list) -> str:
    """A list as compact JSON (a row of the current table)."""
    return json.dumps(values, separators=(",", ":"))


class CurrentTable:
    """The :class:`~sawbench.store.Store` methods that keep and read the ``current`` table."""

    _indexed: bool
    read_only: bool

    def _index_state(self, tables: dict[str, list[str]] | None = None) -> str:
        """Whether the ``current`` table can be read: ``"sound"`` (its columns, the field list of
        this sawbench, its last row that of the latest record; that its rows are JSON lists of
        the field list's length, one per recorded trial, is checked as they are read),
        ``"stale"`` (missing, of schema 1 or of another field list: rebuilt without a word) or
        ``"damaged"``."""
        try:
            if tables is None:
                tables = check_tables(self.path, self._conn)
            if "current" not in tables:
                return "stale"
            row = self._conn.execute("SELECT value FROM meta WHERE key='current_fields'").fetchone()
            if row is None or row[0] != json.dumps(FRAME_FIELDS):
                return "stale"
            if tables["current"] != list(CURRENT_COLUMNS):
                return "damaged"
            # the row written last (REPLACE gives it the highest rowid) is the latest record's: O(log n)
            last = self._conn.execute("SELECT seq FROM current ORDER BY rowid DESC LIMIT 1").fetchone()
            newest = self._conn.execute("SELECT MAX(seq) FROM records").fetchone()
        except sqlite3.DatabaseError:
            return "damaged"
        return "sound" if (last[0] if last else None) == newest[0] else "damaged"

    def _damaged_index(self) -> None:
        warnings.warn(f"{self.path}: the current table (a summary of the records) is damaged; the records were "
                      "read instead" + ("" if self.read_only else ", and the table is rebuilt from them"),
                      SawbenchWarning, stacklevel=3)
        self._indexed = False

    def _try_reindex(self) -> None:
        """Build the ``current`` table (a store of schema 1, of another field list, or with the table
        damaged); skipped if busy (then the store is read from the payloads; the next writer rebuilds it)."""
        try:
            self._conn.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError:
            return
        try:
            self._reindex()
            self._conn.execute("COMMIT")
            self._indexed = True
        except (sqlite3.OperationalError, StoreError):  # a damaged payload is named where it is read
            self._conn.execute("ROLLBACK")
        except BaseException:
            self._conn.execute("ROLLBACK")
            raise

    def _reindex(self) -> None:
        """Rebuild the ``current`` table from the payloads (inside the caller's transaction)."""
        self._conn.execute("DROP TABLE IF EXISTS current")
        self._conn.execute(CURRENT_TABLE)
        rows = self._conn.execute(CURRENT_SQL.format(cols="r.trial_id, r.seq, r.payload")).fetchall()
        self._conn.executemany("INSERT INTO current VALUES (?, ?, ?)",
                               ((tid, seq, compact(frame_values(self._json(p, seq)))) for tid, seq, p in rows))
        self._conn.execute("INSERT OR REPLACE INTO meta VALUES ('current_fields', ?)", (json.dumps(FRAME_FIELDS),))
        self._conn.execute("INSERT OR REPLACE INTO meta VALUES ('schema_version', ?)", (str(STORE_SCHEMA_VERSION),))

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
        rows = self._conn.execute(CURRENT_SQL.format(cols=cols), [f"$.{f}" for f in fields])
        return rows.fetchall()

    def current_rows(self) -> list[list]:
        """``FRAME_FIELDS`` of every trial's current record, as lists in that order (oldest first).

        Read from the ``current`` table (one short JSON row per trial, parsed in one call);
        a store whose table could not be brought up to date (read-only, busy, damaged) is
        read from the payloads instead, with the same result.
        """
        if self._indexed:
            texts = self._conn.execute("SELECT fields FROM current ORDER BY seq").fetchall()
            try:
                rows = json.loads("[" + ",".join(t for (t,) in texts) + "]")
            except (TypeError, ValueError):
                rows = None
            if (rows is not None and all(isinstance(r, list) and len(r) == len(FRAME_FIELDS) for r in rows)
                    and len(rows) == self._conn.execute("SELECT COUNT(DISTINCT trial_id) FROM records").fetchone()[0]):
                return rows
            self._damaged_index()
        rows = self._conn.execute(CURRENT_SQL.format(cols="r.payload, r.seq")).fetchall()
        return [frame_values(self._json(p, seq)) for p, seq in rows]

    def current_states(self) -> dict[str, "RecordState"]:
        """Trial id -> (test, status, version, fell) of every current record: what the stop rule needs."""
        i = {f: FRAME_FIELDS.index(f) for f in ("trial_id", "test", "status", "version", "fell")}
        return {r[i["trial_id"]]: RecordState(r[i["trial_id"]], r[i["test"]], r[i["status"]], r[i["version"]],
                                              r[i["fell"]]) for r in self.current_rows()}

