"""Putting measurements into a campaign: the one write path and its front ends (import, walk, logs)."""
from ..store import RecordConflict, Store
from ..trials.fields import OUTCOME_FIELDS
from ..trials.models import RECORD_SCHEMA_VERSION, RECORD_TYPES, PushRecord, Record, RecordBase, RotationRecord, WalkRecord
from .api import Entry, WriteResult, build_record, pending_trials, prepare_entry, record_trial, stop_rule_records, write_entries
from .frame import load_records
from .importer import ImportResult, import_results

__all__ = [
    "Entry", "ImportResult", "OUTCOME_FIELDS", "RECORD_SCHEMA_VERSION", "RECORD_TYPES", "PushRecord", "Record",
    "RecordBase", "RecordConflict", "RotationRecord", "Store", "WalkRecord", "WriteResult", "build_record",
    "import_results", "load_records", "pending_trials", "prepare_entry", "record_trial", "stop_rule_records",
    "write_entries",
]
