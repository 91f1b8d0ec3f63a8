"""Trial records and the append-only store they live in."""
from .api import commit, make_record, pending_trials, prepare_record, record_trial, stop_rule_records
from .frame import load_records
from .importer import ImportResult, import_results
from .models import (
    OUTCOME_FIELDS, RECORD_SCHEMA_VERSION, RECORD_TYPES, PushRecord, Record, RecordBase, RotationRecord, WalkRecord,
)
from .store import RecordConflict, Store

__all__ = [
    "ImportResult", "OUTCOME_FIELDS", "RECORD_SCHEMA_VERSION", "RECORD_TYPES", "PushRecord", "Record", "RecordBase",
    "RecordConflict", "RotationRecord", "Store", "WalkRecord", "commit", "import_results", "load_records",
    "make_record", "pending_trials", "prepare_record", "record_trial", "stop_rule_records",
]
