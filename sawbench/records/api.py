"""Putting measurements into a campaign: build, validate, apply the stop rule, store.

Every path by which a measurement enters a campaign (``record --set``, the interactive
walk, the CSV import, the browser form, the device, simulation) goes through
:func:`prepare_record` and :func:`commit`, so they accept and refuse the same values.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import pydantic

from .. import __version__
from ..campaign import Campaign, trials_to_skip
from ..errors import ValidationError
from .models import RECORD_TYPES, Record
from .outcome import screen_outcome
from .store import Store


def make_record(campaign: Campaign, row: Mapping, outcome: Mapping[str, Any], *, source: str = "hardware",
                operator: str | None = None, notes: str | None = None, sim: dict | None = None,
                version: int = 1, reason: str | None = None, robot: str | None = None) -> Record:
    """Build and validate a record of trial ``row`` from already-typed ``outcome`` values."""
    test = row["test"]
    fields = dict(outcome)
    payload = {
        "campaign_id": campaign.campaign_id, "trial_id": row["trial_id"], "test": test,
        "controller": row["controller"], "source": source, "robot": robot or campaign.robot,
        "operator": fields.pop("operator", None) or operator or campaign.operator,
        "notes": fields.pop("notes", None) or notes or "", "status": fields.pop("status", "done"),
        "version": version, "reason": reason, "protocol_hash": campaign.protocol_hashes[row["protocol"]],
        "sawbench_version": __version__, "sim": sim,
    }
    payload.update(fields)
    try:
        return RECORD_TYPES[test].model_validate(payload)
    except pydantic.ValidationError as exc:
        problems = [f"{'.'.join(str(x) for x in e['loc']) or 'record'}: {e['msg'].removeprefix('Value error, ')}"
                    for e in exc.errors()]
        raise ValidationError(f"trial {row['trial_id']}: invalid outcome", problems) from None


def prepare_record(campaign: Campaign, trial_id: str, values: Mapping[str, Any], *, source: str = "hardware",
                   operator: str | None = None, reason: str | None = None, allow_suspicious: bool = False,
                   current: Record | None = None, sim: dict | None = None, extra: Mapping[str, Any] | None = None
                   ) -> Record:
    """Parse text ``values`` for a trial, check plausibility and build the next version.

    Suspicious values (likely unit slips) are refused unless ``allow_suspicious``, in which
    case the suspicion is kept in the record's notes. A trial that already has a record
    needs a ``reason`` (a correction).
    """
    row = campaign.trial(trial_id)
    try:
        outcome, suspicions = screen_outcome(row, values)
    except ValueError as exc:
        raise ValidationError(f"trial {trial_id}: {exc}") from None
    if suspicions and not allow_suspicious:
        raise ValidationError(f"trial {trial_id}: suspicious value(s) refused (check the units; pass "
                              "--allow-suspicious to keep them, flagged)", suspicions)
    if suspicions:
        note = "; ".join(f"suspicious: {s}" for s in suspicions)
        outcome["notes"] = (outcome.get("notes", "") + " | " if outcome.get("notes") else "") + note
    if extra:
        outcome.update(extra)
    version = (current.version + 1) if current else 1
    if current is not None and not (reason and reason.strip()):
        raise ValidationError(f"trial {trial_id} already has a record (version {current.version}, "
                              f"status {current.status}); a correction needs --reason")
    return make_record(campaign, row, outcome, source=source, operator=operator, version=version,
                       reason=reason if current else None, sim=sim)


def stop_rule_records(campaign: Campaign, current: Mapping[str, Record], source: str = "hardware",
                      operator: str | None = None) -> list[Record]:
    """``not_run`` records for the trials the stop rule removes, given all current records."""
    fell = {tid: bool(getattr(r, "fell", False)) for tid, r in current.items()
            if r.test == "push" and r.status == "done"}
    recorded = set(current)
    skip = trials_to_skip(campaign.schedule, fell, recorded)
    out = []
    for tid, why in skip.items():
        row = campaign.trial(tid)
        out.append(make_record(campaign, row, {"status": "not_run", "notes": why}, source=source,
                               operator=operator))
    return out


def commit(campaign: Campaign, store: Store, records: list[Record], *, source: str = "hardware",
           operator: str | None = None, expected_version: dict[str, int] | None = None,
           apply_stop_rule: bool = True) -> list[Record]:
    """Store ``records`` and the stop rule's consequences in one transaction."""
    derive = (lambda current: stop_rule_records(campaign, current, source, operator)) if apply_stop_rule else None
    return store.append_many(records, expected_version=expected_version, derive=derive)


def record_trial(campaign: Campaign, trial_id: str, values: Mapping[str, Any], *, source: str = "hardware",
                 operator: str | None = None, reason: str | None = None, allow_suspicious: bool = False,
                 expected_version: int | None = None, extra: Mapping[str, Any] | None = None,
                 log: str | Path | None = None) -> list[Record]:
    """Record one trial (and whatever its stop rule skips); returns the stored records.

    ``log``: the motor log the energy fields in ``extra`` were computed from; it is
    copied into the campaign once the record is valid, and removed again if storing
    the record fails, so a refused record leaves nothing behind.
    """
    with Store.open(campaign.path) as store:
        current = store.latest(trial_id)
        rec = prepare_record(campaign, trial_id, values, source=source, operator=operator, reason=reason,
                             allow_suspicious=allow_suspicious, current=current, extra=extra)
        ev = {trial_id: expected_version} if expected_version is not None else None
        new_copy = None
        if log is not None:
            digest, rel, is_new = store.store_log(log)
            if digest != rec.log_sha256:
                if is_new:
                    (store.folder / rel).unlink()
                raise ValidationError(f"{log}: the file changed while it was read; try again")
            new_copy = store.folder / rel if is_new else None
        try:
            return commit(campaign, store, [rec], source=source, operator=operator, expected_version=ev)
        except BaseException:
            if new_copy is not None:
                new_copy.unlink(missing_ok=True)
            raise


def pending_trials(campaign: Campaign, store: Store) -> list[dict]:
    """Schedule rows without a record, in run order."""
    done = store.current()
    return [r for r in sorted(campaign.schedule, key=lambda r: r["order"]) if r["trial_id"] not in done]
