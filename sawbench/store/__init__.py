"""The record store: an append-only SQLite file inside the campaign folder.

- WAL mode; every accepted entry (a record, or a record plus the trials its stop rule
  skips) is one transaction, so a crash loses nothing accepted and leaves nothing half
  written.
- Append-only: a correction is a new version of the trial's record; the latest version
  is current; the history stays readable.
- ``meta.schema_version`` guards against an older sawbench opening a newer store;
  ``meta.campaign_id`` names the campaign the store belongs to (a store of another
  campaign is refused, :mod:`~sawbench.store.identity`), ``meta.store_id`` the store itself.
- Opening never harms a store (:mod:`~sawbench.store.opening`): a ``-wal`` log that does
  not belong to it is never applied (:mod:`~sawbench.store.wal`), a damaged store is refused
  before anything is written, and commands that only read open it read-only, creating no
  file beside it.
- The ``current`` table keeps, per trial, the fields of its current version that reports
  read (``FRAME_FIELDS``), written in the same transaction as the record, so a report reads
  one short row per trial instead of parsing every payload. It is derived data: the
  payloads stay the truth, and the table is rebuilt from them by a writer when it is
  missing, damaged, of schema 1 or of another field list (a reader reads the payloads then).
- Logs (energy) are copied into ``logs/`` under their sha256, so a report can be rebuilt
  from the folder alone.
- The ``submissions`` table maps the id a form submission carries to what it stored, in
  the same transaction, so a repeated submission (a retry, a double tap, a replayed
  offline queue) stores nothing more and can be answered as the first one was. It is
  created when first needed; a store without it reads as having no submissions.
"""
from .conflicts import DuplicateSubmission, RecordConflict, Submission
from .core import RecordState, Store
from .logfiles import files_sha256, log_store_path, sha256_file
from .schema import FRAME_FIELDS, STORE_FILE, STORE_SCHEMA_VERSION, frame_values

__all__ = ["DuplicateSubmission", "FRAME_FIELDS", "RecordConflict", "RecordState", "STORE_FILE",
           "STORE_SCHEMA_VERSION", "Store", "Submission", "files_sha256", "frame_values", "log_store_path",
           "sha256_file"]
