"""Importing a filled ``results.csv``: all rows or none.

Rows whose measurement columns are all blank are skipped (not yet run), and so are rows
identical to the trial's current record (re-importing a sheet filled a bit more each
day adds only the new rows). Every other row is validated exactly like ``record
--set``; if any row is bad, nothing is imported and every bad row is listed with its
line number and reason.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from ..campaign import Campaign
from ..errors import SawbenchError, ValidationError
from .api import commit, prepare_record
from .models import OUTCOME_FIELDS
from .store import Store

_MEASURES = {f for fields in OUTCOME_FIELDS.values() for f in fields} | {"status"}


def import_results(campaign: Campaign, csv_path: str | Path, *, operator: str | None = None,
                   allow_suspicious: bool = False, reason: str | None = None) -> "ImportResult":
    """Validate every filled row of ``csv_path``, then store them in one transaction.

    Trials that already have a different record are corrections and need ``reason``;
    rows identical to the current record are skipped. Returns an :class:`ImportResult`.
    """
    path = Path(csv_path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh, strict=True)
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
            rows = []
            for r in reader:
                rows.append((reader.line_num, r))
    except FileNotFoundError:
        raise ValidationError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ValidationError(f"{path}: is a folder; expected a CSV file") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ValidationError(f"{path}: line {getattr(reader, 'line_num', '?')}: not a readable CSV file: {exc}") from None
    problems, records, seen, unchanged = [], [], {}, []
    with Store.open(campaign.path) as store:
        current = store.current()
        for line, row in rows:
            if None in row:
                problems.append(f"{path}:{line}: more cells than columns")
                continue
            tid = (row.get("trial_id") or "").strip()
            values = {k: v for k, v in row.items() if k in _MEASURES or k in ("notes", "operator")}
            if not any((values.get(k) or "").strip() for k in _MEASURES):
                continue
            if tid in seen:
                problems.append(f"{path}:{line}: trial {tid} appears again (first on line {seen[tid]})")
                continue
            seen[tid] = line
            try:
                trial = campaign.trial(tid)
                test = trial["test"]
                given_test = (row.get("test") or "").strip()
                if given_test and given_test != test:
                    raise ValidationError(f"test column says {given_test!r} but trial {tid} is a {test} trial")
                relevant = {k: v for k, v in values.items()
                            if k in OUTCOME_FIELDS[test] or k in ("status", "notes", "operator")}
                stray = [k for k in values if k in _MEASURES and k not in relevant and (values[k] or "").strip()]
                if stray:
                    raise ValidationError(f"column(s) {', '.join(stray)} do not apply to a {test} trial")
                if _unchanged(campaign, tid, relevant, current.get(tid)):
                    unchanged.append(tid)
                    continue
                records.append(prepare_record(campaign, tid, relevant, operator=operator, reason=reason,
                                              allow_suspicious=allow_suspicious, current=current.get(tid)))
            except SawbenchError as exc:  # collect every bad row, then refuse them all
                problems.append(f"{path}:{line}: {str(exc).replace(chr(10), ' ')}")
        if problems:
            raise ValidationError(f"{path}: nothing imported; {len(problems)} bad row(s)", problems)
        stored = commit(campaign, store, records, operator=operator) if records else []
        return ImportResult(stored=stored, imported=[r.trial_id for r in records], unchanged=unchanged)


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


def _unchanged(campaign: Campaign, trial_id: str, values: dict, current) -> bool:
    """True when the row says exactly what the trial's current record says."""
    if current is None:
        return False
    try:
        candidate = prepare_record(campaign, trial_id, values, current=None, allow_suspicious=True,
                                   operator=current.operator)
    except SawbenchError:  # not a valid record, so not the same as the current one
        return False
    keys = set(OUTCOME_FIELDS[current.test]) | {"status", "notes"}
    old, new = current.model_dump(), candidate.model_dump()
    return all(old.get(k) == new.get(k) for k in keys if k in values or k == "status")


def _known_columns() -> set[str]:
    from ..campaign import RESULT_COLUMNS
    return set(RESULT_COLUMNS)
