"""Importing a filled ``results.csv``: all rows or none.

Rows whose measurement columns are all blank are skipped (not yet run), and so are rows
identical to the trial's current record (re-importing a sheet filled a bit more each
day adds only the new rows). Every other row is validated exactly like ``record
--set``; if any row is bad, nothing is imported and every bad row is listed with its
line number and reason.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from ..campaign import Campaign
from ..errors import SawbenchError, ValidationError
from ..inputs import MIB, read_text
from ..store import Store
from ..trials.fields import LOG_INPUTS, OUTCOME_FIELDS, RESULT_COLUMNS, TEXT_FIELDS
from .api import Entry, prepare_entry, write_entries
from .outcome import parse_log_window

#: Largest results CSV an import reads (a 100 000-trial campaign's filled results.csv is about 10 MiB).
MAX_IMPORT_BYTES = 64 * MIB

_MEASURES = {f for fields in OUTCOME_FIELDS.values() for f in fields} | {"status"}


def import_results(campaign: Campaign, csv_path: str | Path, *, operator: str | None = None,
                   allow_suspicious: bool = False, reason: str | None = None) -> "ImportResult":
    """Validate every filled row of ``csv_path``, then store them in one transaction.

    Trials that already have a different record are corrections and need ``reason``;
    rows identical to the current record are skipped. Returns an :class:`ImportResult`.
    """
    path = Path(csv_path)
    text = read_text(path, MAX_IMPORT_BYTES, "CSV file").removeprefix("\ufeff")
    reader = csv.DictReader(io.StringIO(text, newline=""), strict=True)
    rows, start = [], 1  # start: the line the record being read begins on
    try:
        if not reader.fieldnames or "trial_id" not in reader.fieldnames:
            raise ValidationError(f"{path}: line 1: expected a header with a trial_id column "
                                  f"(the results.csv written by `sawbench plan`)")
        unknown = [c for c in reader.fieldnames if c not in _known_columns()]
        if unknown:
            raise ValidationError(f"{path}: line 1: unknown column(s) {', '.join(unknown)}; expected "
                                  "the columns of results.csv")
        repeated = sorted({c for c in reader.fieldnames if reader.fieldnames.count(c) > 1})
        if repeated:
            raise ValidationError(f"{path}: line 1: column(s) {', '.join(repeated)} appear more than once")
        start = reader.line_num + 1
        for r in reader:
            rows.append((start, r))
            start = reader.line_num + 1
    except csv.Error as exc:
        raise ValidationError(f"{path}: line {start}: not a readable CSV file: {exc}") from None
    problems, entries, seen, unchanged = [], [], {}, []
    with Store.open(campaign.path, campaign_id=campaign.campaign_id) as store:
        current = store.current()
        for line, row in rows:
            if None in row:
                problems.append(f"{path}:{line}: more cells than columns")
                continue
            tid = (row.get("trial_id") or "").strip()
            values = {k: v for k, v in row.items() if (k in _MEASURES or k in TEXT_FIELDS) and k not in LOG_INPUTS}
            log_text, window_text, format_text = ((row.get(k) or "").strip() for k in LOG_INPUTS)
            if not log_text and not any((values.get(k) or "").strip() for k in _MEASURES):
                continue
            if tid in seen:
                problems.append(f"{path}:{line}: trial {tid} appears again (first on line {seen[tid]})")
                continue
            seen[tid] = line
            try:
                test = campaign.trial(tid).test
                given_test = (row.get("test") or "").strip()
                if given_test and given_test != test:
                    raise ValidationError(f"test column says {given_test!r} but trial {tid} is a {test} trial")
                relevant = {k: v for k, v in values.items() if k in OUTCOME_FIELDS[test] or k in TEXT_FIELDS}
                stray = [k for k in values if k in _MEASURES and k not in relevant and (values[k] or "").strip()]
                if stray:
                    raise ValidationError(f"column(s) {', '.join(stray)} do not apply to a {test} trial")
                entry = Entry(tid, relevant, reason=reason, where=f"{path}:{line}", **_log_inputs(path, log_text,
                                                                                                window_text, format_text))
                if entry.log is None and _unchanged(campaign, entry, current.get(tid)):
                    unchanged.append(tid)
                    continue
                # screen every row now, so every bad row is listed (the write screens them again)
                prepare_entry(campaign, entry, current.get(tid), operator=operator, allow_suspicious=allow_suspicious)
                entries.append(entry)
            except SawbenchError as exc:  # collect every bad row, then refuse them all
                problems.append(f"{path}:{line}: {str(exc).replace(chr(10), ' ')}")
        if problems:
            raise ValidationError(f"{path}: nothing imported; {len(problems)} bad row(s)", problems)
        result = write_entries(campaign, entries, operator=operator, allow_suspicious=allow_suspicious,
                               store=store) if entries else None
    stored = result.stored if result else []
    return ImportResult(stored=stored, imported=[e.trial_id for e in entries], unchanged=unchanged)


@dataclass
class ImportResult:
    """What an import stored: the imported rows' records plus the stop rule's ``not_run`` records."""

    stored: list
    imported: list[str]
    unchanged: list[str]

    @property
    def not_run_by_stop_rule(self) -> list[str]:
        """Trials the stop rule marked not run as a consequence of this import."""
        return [r.trial_id for r in self.stored if r.trial_id not in set(self.imported)]


def _unchanged(campaign: Campaign, entry: Entry, current) -> bool:
    """True when the row says exactly what the trial's current record says."""
    if current is None:
        return False
    try:
        candidate = prepare_entry(campaign, Entry(entry.trial_id, entry.values), None, allow_suspicious=True,
                                  operator=current.operator)
    except SawbenchError:  # not a valid record, so not the same as the current one
        return False
    keys = set(OUTCOME_FIELDS[current.test]) | {"status", "notes"}
    old, new = current.model_dump(), candidate.model_dump()
    return all(old.get(k) == new.get(k) for k in keys if k in entry.values or k == "status")


def _log_inputs(csv_path: Path, log_text: str, window_text: str, format_text: str) -> dict:
    """The log, window and log format of a row (paths relative to the CSV file's folder)."""
    if not log_text:
        if window_text or format_text:
            raise ValidationError("log_window_s and log_format: given without a log")
        return {}

    def resolve(text: str, column: str) -> Path:
        p = Path(text)
        p = p if p.is_absolute() else csv_path.parent / p
        if not p.exists():
            raise ValidationError(f"{column}: no such file or folder {p}")
        return p

    return {"log": resolve(log_text, "log"), "window_s": parse_log_window(window_text),
            "log_format": resolve(format_text, "log_format") if format_text else None}


def _known_columns() -> set[str]:
    return set(RESULT_COLUMNS)
