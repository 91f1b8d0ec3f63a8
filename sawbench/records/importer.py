"""Importing a filled ``results.csv``: all rows or none.

Rows whose measurement columns are all blank are skipped (not yet run). Every other
row is validated exactly like ``record --set``; if any row is bad, nothing is imported
and every bad row is listed with its line number and reason.
"""
from __future__ import annotations

import csv
from pathlib import Path

from ..campaign import Campaign
from ..errors import ValidationError
from .api import commit, prepare_record
from .models import OUTCOME_FIELDS
from .store import Store

_MEASURES = {f for fields in OUTCOME_FIELDS.values() for f in fields} | {"status"}


def import_results(campaign: Campaign, csv_path: str | Path, *, operator: str | None = None,
                   allow_suspicious: bool = False, reason: str | None = None) -> list:
    """Validate every filled row of ``csv_path``, then store them in one transaction.

    Trials that already have a record are corrections and need ``reason``. Returns the
    stored records (including ``not_run`` records added by the stop rule).
    """
    path = Path(csv_path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            if not reader.fieldnames or "trial_id" not in reader.fieldnames:
                raise ValidationError(f"{path}: line 1: expected a header with a trial_id column "
                                      f"(the results.csv written by `sawbench plan`)")
            unknown = [c for c in reader.fieldnames if c not in _known_columns()]
            if unknown:
                raise ValidationError(f"{path}: line 1: unknown column(s) {', '.join(unknown)}")
            rows = [(i, r) for i, r in enumerate(reader, start=2)]
    except FileNotFoundError:
        raise ValidationError(f"{path}: no such file") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ValidationError(f"{path}: not a readable CSV file: {exc}") from None
    problems, records, seen = [], [], {}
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
                records.append(prepare_record(campaign, tid, relevant, operator=operator, reason=reason,
                                              allow_suspicious=allow_suspicious, current=current.get(tid)))
            except Exception as exc:  # collect every bad row, then refuse them all
                if not isinstance(exc, (ValidationError,)) and not hasattr(exc, "exit_code"):
                    raise
                problems.append(f"{path}:{line}: {str(exc).replace(chr(10), ' ')}")
        if problems:
            raise ValidationError(f"{path}: nothing imported; {len(problems)} bad row(s)", problems)
        return commit(campaign, store, records, operator=operator)


def _known_columns() -> set[str]:
    from ..campaign import RESULT_COLUMNS
    return set(RESULT_COLUMNS)
