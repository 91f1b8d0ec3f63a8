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
from ..errors import SawbenchError, ValidationError, brief
from ..inputs import MIB, read_text
from ..store import Store
from ..trials.fields import LOG_INPUTS, OUTCOME_FIELDS, RESULT_COLUMNS, TEXT_FIELDS
from .api import Entry, prepare_entry, write_entries
from .outcome import parse_log_window

#: Largest results CSV an import reads (a 100 000-trial campaign's filled results.csv is about 10 MiB).
MAX_IMPORT_BYTES = 64 * MIB

_MEASURES = {f for fields in OUTCOME_FIELDS.values() for f in fields} | {"status"}


#: An import stops screening rows after this many bad ones (the rest are only counted).
MAX_PROBLEMS = 50


def import_results(campaign: Campaign, csv_path: str | Path, *, operator: str | None = None,
                   allow_suspicious: bool = False, reason: str | None = None) -> "ImportResult":
    """Validate every filled row of ``csv_path``, then store them in one transaction.

    Trials that already have a different record are corrections and need ``reason``;
    rows identical to the current record are skipped. Returns an :class:`ImportResult`.
    Rows are read one at a time; after :data:`MAX_PROBLEMS` bad rows the rest are only
    counted (a file of a million unknown trials is refused in seconds, its first bad rows
    named and the others summed up).
    """
    path = Path(csv_path)
    text = read_text(path, MAX_IMPORT_BYTES, "CSV file").removeprefix("\ufeff")
    reader = csv.DictReader(io.StringIO(text, newline=""), strict=True)
    planned = {t.trial_id for t in campaign.schedule}
    problems, entries, seen, unchanged = [], [], {}, []
    more = {"unknown": 0, "other": 0}
    filled = 0
    start = 1  # the line the record being read begins on
    with Store.open(campaign.path, campaign_id=campaign.campaign_id) as store:
        current = store.current()
        try:
            _check_header(path, reader)
            start = reader.line_num + 1
            for row in reader:
                line, start = start, reader.line_num + 1
                tid = (row.get("trial_id") or "").strip()
                if None not in row and not _filled(row):
                    continue
                filled += 1
                if len(problems) >= MAX_PROBLEMS:
                    more["unknown" if tid not in planned else "other"] += 1
                    continue
                problem = _screen_row(campaign, path, line, row, tid, planned, seen, current, entries, unchanged,
                                      operator=operator, allow_suspicious=allow_suspicious, reason=reason,
                                      suggest=len(problems) < 3)
                if problem:
                    problems.append(problem)
        except csv.Error as exc:
            raise ValidationError(f"{path}: line {start}: not a readable CSV file: {exc}") from None
        if problems:
            extra = []
            if more["unknown"]:
                extra.append(f"{more['unknown']:,} more row(s) name trials this campaign does not plan")
            if more["other"]:
                extra.append(f"{more['other']:,} more filled row(s) were not checked")
            n = len(problems) + more["unknown"] + more["other"]
            raise ValidationError(f"{path}: nothing imported; {len(problems)} bad row(s)"
                                  + (f" shown, stopped after {MAX_PROBLEMS} ({n:,} rows in all not imported: "
                                     + "; ".join(extra) + ")" if extra else ""), problems)
        result = write_entries(campaign, entries, operator=operator, allow_suspicious=allow_suspicious,
                               store=store) if entries else None
    stored = result.stored if result else []
    return ImportResult(stored=stored, imported=[e.trial_id for e in entries], unchanged=unchanged, filled=filled)


def _check_header(path: Path, reader: csv.DictReader) -> None:
    if not reader.fieldnames or "trial_id" not in reader.fieldnames:
        raise ValidationError(f"{path}: line 1: expected a header with a trial_id column "
                              f"(the results.csv written by `sawbench plan`)")
    unknown = [c for c in reader.fieldnames if c not in _known_columns()]
    if unknown:
        names = ", ".join(c if len(c) <= 60 else brief(c) for c in unknown[:10])
        raise ValidationError(f"{path}: line 1: unknown column(s) {names}; expected the columns of results.csv")
    repeated = sorted({c for c in reader.fieldnames if reader.fieldnames.count(c) > 1})
    if repeated:
        raise ValidationError(f"{path}: line 1: column(s) {', '.join(repeated)} appear more than once")


def _filled(row: dict) -> bool:
    """Whether a row gives any measurement (an outcome, a status or a log); blank rows are trials not yet run."""
    return any((row.get(k) or "").strip() for k in _MEASURES) or bool((row.get(LOG_INPUTS[0]) or "").strip())


def _screen_row(campaign: Campaign, path: Path, line: int, row: dict, tid: str, planned: set[str],
                seen: dict[str, int], current: dict, entries: list, unchanged: list, **how) -> str | None:
    """Check one filled row: add its entry (or note it unchanged); the problem with it, if any."""
    if None in row:
        return f"{path}:{line}: more cells than columns"
    if tid in seen:
        return f"{path}:{line}: trial {brief(tid)} appears again (first on line {seen[tid]})"
    seen[tid] = line
    if tid not in planned:  # the first few with close matches (each a search of every planned id)
        if how.pop("suggest", False):
            try:
                campaign.trial(tid)
            except SawbenchError as exc:
                return f"{path}:{line}: {exc}"
        return f"{path}:{line}: unknown trial {brief(tid)} (not in {campaign.path / 'schedule.csv'})"
    how.pop("suggest", None)
    values = {k: v for k, v in row.items() if (k in _MEASURES or k in TEXT_FIELDS) and k not in LOG_INPUTS}
    log_text, window_text, format_text = ((row.get(k) or "").strip() for k in LOG_INPUTS)
    try:
        test = campaign.trial(tid).test
        given_test = (row.get("test") or "").strip()
        if given_test and given_test != test:
            raise ValidationError(f"test column says {brief(given_test)} but trial {tid} is a {test} trial")
        relevant = {k: v for k, v in values.items() if k in OUTCOME_FIELDS[test] or k in TEXT_FIELDS}
        stray = [k for k in values if k in _MEASURES and k not in relevant and (values[k] or "").strip()]
        if stray:
            raise ValidationError(f"column(s) {', '.join(stray)} do not apply to a {test} trial")
        entry = Entry(tid, relevant, reason=how["reason"], where=f"{path}:{line}",
                      **_log_inputs(path, log_text, window_text, format_text))
        if entry.log is None and _unchanged(campaign, entry, current.get(tid)):
            unchanged.append(tid)
            return None
        # screen every row now, so every bad row is listed (the write screens them again)
        prepare_entry(campaign, entry, current.get(tid), operator=how["operator"],
                      allow_suspicious=how["allow_suspicious"])
        entries.append(entry)
    except SawbenchError as exc:  # collect every bad row, then refuse them all
        return f"{path}:{line}: {str(exc).replace(chr(10), ' ')}"
    return None


@dataclass
class ImportResult:
    """What an import stored: the imported rows' records plus the stop rule's ``not_run`` records;
    ``filled``: how many rows of the file gave a measurement (0: a blank template)."""

    stored: list
    imported: list[str]
    unchanged: list[str]
    filled: int = 0

    @property
    def not_run_by_stop_rule(self) -> list[str]:
        """Trials the stop rule marked not run as a consequence of this import."""
        return [r.trial_id for r in self.stored if r.trial_id not in set(self.imported)]

    def summary(self, csv_path: str | Path, campaign_dir: str | Path) -> str:
        """What ``record --import`` prints: the counts, or for a file with no filled row, how to fill one."""
        if not self.filled:
            return (f"{csv_path}: no row is filled in (every outcome column is blank), so nothing was imported. "
                    "Fill in the outcome of each trial that was run, in its row: for a push trial the column "
                    "fell (yes or no), for a rotation trial drift_m and actual_rotation_deg or angle_error_deg, "
                    "for a walk distance_m; save the file as CSV and import it again. Or record one trial "
                    f"now: sawbench record {campaign_dir} --trial TRIAL_ID --set fell=no")
        return (f"imported {len(self.imported)} trial(s) from {csv_path}; {len(self.not_run_by_stop_rule)} marked "
                f"not run by the stop rule; {len(self.unchanged)} unchanged")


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
