"""The store's file and tables: names, columns, the SQL that makes them, and what the
``current`` table keeps per trial."""
from __future__ import annotations

from ..trials.fields import OUTCOME_COLUMNS

STORE_FILE = "store.sqlite"
STORE_SCHEMA_VERSION = 2
#: Record fields (dotted paths into nested ones) kept per trial in the ``current`` table.
FRAME_FIELDS: list[str] = list(dict.fromkeys(
    ["trial_id", "source", "status", "version", "recorded_at", "operator", "notes", "robot", "test"]
    + OUTCOME_COLUMNS + ["log_file", "sim.robot_mass_kg"]))
#: The columns sawbench reads from each table (a table lacking one is damaged).
RECORD_COLUMNS = ("seq", "trial_id", "version", "status", "recorded_at", "payload")
META_COLUMNS = ("key", "value")
CURRENT_COLUMNS = ("trial_id", "seq", "fields")

CURRENT_TABLE = "CREATE TABLE IF NOT EXISTS current (trial_id TEXT PRIMARY KEY, seq INTEGER NOT NULL, fields TEXT NOT NULL)"
SUBMISSIONS_TABLE = ("CREATE TABLE IF NOT EXISTS submissions (submission_id TEXT PRIMARY KEY, "
                     "trial_id TEXT NOT NULL, version INTEGER NOT NULL, stored TEXT NOT NULL)")
#: Pushes the impulse applicator fired that no trial record carries (the trial was skipped, taken
#: again or not stored): kept with their time and the device's record, never discarded.
ORPHAN_PULLS_TABLE = ("CREATE TABLE IF NOT EXISTS orphan_pulls (id INTEGER PRIMARY KEY AUTOINCREMENT, "
                      "trial_id TEXT NOT NULL, fired_at TEXT NOT NULL, stored_at TEXT NOT NULL, "
                      "reason TEXT NOT NULL, pull TEXT NOT NULL)")
#: The current version of every trial, in the order the trials were first stored.
CURRENT_SQL = ("SELECT {cols} FROM records r JOIN (SELECT trial_id, MAX(version) v FROM records GROUP BY trial_id) m"
               " ON r.trial_id = m.trial_id AND r.version = m.v ORDER BY r.seq")

SCHEMA = """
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
""" + CURRENT_TABLE + ";\n"


def frame_values(payload: dict, paths: list[str] = FRAME_FIELDS) -> list:
    """The values of ``paths`` in a record's JSON payload (None where absent)."""
    out = []
    for path in paths:
        v = payload
        for part in path.split("."):
            v = v.get(part) if isinstance(v, dict) else None
        out.append(v)
    return out
