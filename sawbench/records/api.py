"""The one write path: every measurement enters a campaign's store through :func:`write_entries`.

Typed values (``record --set``), the interactive walk, the CSV import, the browser form,
the impulse applicator, a motor log and the simulation all describe what they measured
as :class:`Entry` objects. :func:`write_entries` then, for all of them alike:

1. screens every value (typed *and* measured) with the same parsers and plausibility
   checks (:func:`~sawbench.records.outcome.screen_outcome`);
2. measures what the trial's log gives, if one is given (a walk's energy and distance,
   a rotation's angle and drift: :func:`~sawbench.records.energy.log_fields`);
3. builds the next version of each trial's record (a correction needs a reason);
4. refuses the whole batch, listing every problem, if any entry is bad;
5. copies the logs into the campaign and stores the records together with the stop
   rule's ``not_run`` records in one transaction (all or nothing).
"""
from __future__ import annotations

import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Collection, Mapping

import pydantic

from .. import __version__
from ..campaign import Campaign, trials_to_skip
from ..errors import SawbenchError, ValidationError
from ..store import Store
from ..trials.models import RECORD_TYPES, Record
from ..trials.trial import TestName, Trial
from .outcome import screen_outcome


@dataclass
class Entry:
    """One trial's measurement on its way into the store.

    ``values``: what a person gave (text or typed values, field names of the registry, plus
    status, operator, notes). ``measured``: what an instrument or the simulation produced
    (the applicator's timing, a simulated outcome); screened exactly like ``values``.
    ``log`` (with ``window_s`` and ``log_format``): a log (motor log, bag, MCAP, pose log)
    the trial's energy, rotation, distance or drift are measured from. ``reason``: why an
    already recorded trial is corrected. ``expected_version``: the
    version the caller saw (a form), so a concurrent write is refused rather than
    overwritten. ``sim``: the simulation's provenance. ``where``: how to name the entry in
    error messages (e.g. ``results.csv:7``).
    """

    trial_id: str
    values: Mapping[str, Any] = field(default_factory=dict)
    measured: Mapping[str, Any] | None = None
    log: str | Path | None = None
    window_s: tuple[float, float] | None = None
    log_format: str | Path | None = None
    reason: str | None = None
    expected_version: int | None = None
    sim: dict | None = None
    operator: str | None = None
    where: str | None = None


def build_record(campaign: Campaign, trial: Trial, outcome: Mapping[str, Any], *, source: str = "hardware",
                 operator: str | None = None, sim: dict | None = None, version: int = 1,
                 reason: str | None = None, robot: str | None = None) -> Record:
    """Validate an already screened ``outcome`` of ``trial`` as a record (the record model's checks)."""
    fields = dict(outcome)
    payload = {
        "campaign_id": campaign.campaign_id, "trial_id": trial.trial_id, "test": trial.test,
        "controller": trial.controller, "source": source, "robot": robot or campaign.robot,
        "operator": fields.pop("operator", None) or operator or campaign.operator,
        "notes": fields.pop("notes", None) or "", "status": fields.pop("status", "done"),
        "version": version, "reason": reason, "protocol_hash": campaign.protocol_hashes[trial.protocol],
        "sawbench_version": __version__, "sim": sim,
    }
    payload.update(fields)
    try:
        return RECORD_TYPES[trial.test].model_validate(payload)
    except pydantic.ValidationError as exc:
        problems = [f"{'.'.join(str(x) for x in e['loc']) or 'record'}: {e['msg'].removeprefix('Value error, ')}"
                    for e in exc.errors()]
        raise ValidationError(f"trial {trial.trial_id}: invalid outcome", problems) from None


def prepare_entry(campaign: Campaign, entry: Entry, current: Record | None, *, source: str = "hardware",
                  operator: str | None = None, robot: str | None = None, allow_suspicious: bool = False
                  ) -> Record:
    """Screen one entry and build the record it would store (nothing is written).

    Raises :class:`ValidationError` naming the trial and every problem. Suspicious values
    (likely unit slips) are refused unless ``allow_suspicious``, in which case they are
    kept, flagged in the record's notes.
    """
    trial = campaign.trial(entry.trial_id)
    measured = dict(entry.measured or {})
    if entry.log is not None:
        from .energy import log_fields
        measured.update(log_fields(campaign, trial, entry.log, entry.window_s, entry.log_format))
    try:
        outcome, suspicions = screen_outcome(trial, entry.values, measured)
    except ValueError as exc:
        raise ValidationError(f"trial {trial.trial_id}: {exc}") from None
    if entry.log is not None:
        from .energy import missing_from_log
        missing = missing_from_log(trial, entry.log, outcome)
        if missing:
            raise ValidationError(f"trial {trial.trial_id}: {missing}")
    if current is not None and not outcome.get("notes"):
        outcome["notes"] = current.notes  # a correction keeps the earlier notes unless it gives new ones
    if suspicions and not allow_suspicious:
        raise ValidationError(f"trial {trial.trial_id}: suspicious value(s) refused (check the units; pass "
                              "--allow-suspicious to keep them, flagged)", suspicions)
    if suspicions:
        note = "; ".join(f"suspicious: {s}" for s in suspicions)
        outcome["notes"] = (outcome.get("notes", "") + " | " if outcome.get("notes") else "") + note
    reason = entry.reason
    if current is not None and current.status == "pending" and not (reason and reason.strip()):
        reason = f"run: {current.reason}"  # the trial was offered again; its outcome needs no other reason
    if current is not None and not (reason and reason.strip()):
        raise ValidationError(f"trial {trial.trial_id} already has a record (version {current.version}, "
                              f"status {current.status}); a correction needs --reason")
    earlier = current.operator if current is not None else None  # a correction keeps who ran the trial
    return build_record(campaign, trial, outcome, source=source, operator=entry.operator or operator or earlier,
                        sim=entry.sim, version=(current.version + 1) if current else 1,
                        reason=reason if current else None, robot=robot)


def stop_rule_records(campaign: Campaign, current: Mapping[str, Record], *, source: str = "hardware",
                      operator: str | None = None, robot: str | None = None,
                      running: Collection[str] = (), notes_of: Callable[[str], str] | None = None) -> list[Record]:
    """The stop rule's consequences, given all current records (their states suffice).

    ``not_run`` records for the trials the stop rule removes; and, when a correction took
    back the fall that made the rule skip a trial (an undo), a ``pending`` version of that
    trial's ``not_run`` record, with the reason, so it is offered again; a ``pending`` trial
    that a new fall skips gets its ``not_run`` again. ``running``: trials being run right
    now (parallel simulation); they keep their own result. ``notes_of(trial_id)``: a not-run
    record's notes (only a not_run the stop rule wrote, whose notes say so, is withdrawn;
    without it none is).
    """
    fell = {tid: bool(getattr(r, "fell", False)) for tid, r in current.items()
            if r.test == TestName.PUSH and r.status == "done"}
    held = {tid for tid, r in current.items() if r.status != "pending"} | set(running)
    skip = trials_to_skip(campaign.schedule, fell, held)
    out = []
    for tid, why in sorted(skip.items(), key=lambda kv: campaign.trial(kv[0]).order):
        was = current.get(tid)
        out.append(build_record(campaign, campaign.trial(tid), {"status": "not_run", "notes": why}, source=source,
                                operator=operator, robot=robot, version=was.version + 1 if was else 1,
                                reason=f"skipped again: {why}" if was else None))
    return out + _withdrawn_skips(campaign, current, fell, held, notes_of, source=source, operator=operator,
                                  robot=robot)


#: The notes the stop rule writes on a not_run record name the trial whose fall caused it.
_RULE_NOTE = re.compile(r"stop rule [\w_]+: (?:weaker impulse )?(?P<trial>\S+) fell")


def _withdrawn_skips(campaign: Campaign, current: Mapping[str, Record], fell: Mapping[str, bool], held: set[str],
                     notes_of: Callable[[str], str] | None, **how) -> list[Record]:
    """``pending`` versions of the stop rule's not_run records that no fall justifies any more."""
    ruled = {t.trial_id for t in campaign.schedule if t.test == TestName.PUSH and not t.is_search_slot
             and t.stop_rule in ("first_failure", "escalation")}
    not_run = {tid for tid, r in current.items() if r.status == "not_run" and tid in ruled}
    if not not_run or notes_of is None:
        return []
    still = trials_to_skip(campaign.schedule, fell, held - not_run)  # the skips if none were recorded yet
    out = []
    for tid in sorted(not_run - set(still), key=lambda t: campaign.trial(t).order):
        m = _RULE_NOTE.fullmatch((notes_of(tid) or "").strip())
        if m is None:  # a not_run a person entered, or one the simulation's search wrote: it stays
            continue
        reason = f"offered again: the stop rule no longer skips it ({m['trial']} is no longer recorded as a fall)"
        out.append(build_record(campaign, campaign.trial(tid), {"status": "pending"}, version=current[tid].version + 1,
                                reason=reason, source=how["source"], operator=how["operator"], robot=how["robot"]))
    return out


@dataclass
class WriteResult:
    """What one call of :func:`write_entries` stored."""

    records: list[Record]          # the entries' records, in the order given
    not_run: list[Record]          # the stop rule's consequences, stored in the same transaction

    @property
    def stored(self) -> list[Record]:
        """Everything stored: the entries' records, then the stop rule's."""
        return self.records + self.not_run


def write_entries(campaign: Campaign, entries: list[Entry], *, source: str = "hardware",
                  operator: str | None = None, robot: str | None = None, allow_suspicious: bool = False,
                  apply_stop_rule: bool = True, running: Collection[str] = (),
                  store: Store | None = None, submission_id: str | None = None) -> WriteResult:
    """Screen, validate and store ``entries`` with the stop rule's consequences, all or nothing.

    Every bad entry is reported (named by its ``where`` or trial id) in one
    :class:`ValidationError`, and then nothing is stored. Logs are copied into the campaign
    only when the records are accepted. An empty ``entries`` list stores just what the
    stop rule implies (a resumed simulation). ``store``: an open store to use (else the
    campaign's is opened and closed). ``submission_id``: the id of the form submission the
    entries come from; one already stored raises :class:`~sawbench.store.DuplicateSubmission`
    and stores nothing (a retried or replayed submission records once).
    """
    if store is None:
        with Store.open(campaign.path, campaign_id=campaign.campaign_id) as opened:
            return write_entries(campaign, entries, source=source, operator=operator, robot=robot,
                                 allow_suspicious=allow_suspicious, apply_stop_rule=apply_stop_rule,
                                 running=running, store=opened, submission_id=submission_id)
    problems: list[str] = []
    records: list[Record] = []
    seen: dict[str, str] = {}
    for e in entries:
        label = e.where or e.trial_id
        if e.trial_id in seen:
            problems.append(f"{label}: trial {e.trial_id} appears again (first at {seen[e.trial_id]})")
            continue
        seen[e.trial_id] = label
        try:
            records.append(prepare_entry(campaign, e, store.latest(e.trial_id), source=source, operator=operator,
                                         robot=robot, allow_suspicious=allow_suspicious))
        except SawbenchError as exc:
            if len(entries) == 1:
                raise  # one entry: its own error, as it was
            problems.append(f"{label}: " + " ".join(line.strip() for line in str(exc).splitlines()))
    if problems:
        raise ValidationError(f"nothing stored; {len(problems)} bad entr{'y' if len(problems) == 1 else 'ies'}",
                              problems)
    expected = {e.trial_id: e.expected_version for e in entries if e.expected_version is not None}
    copies = _copy_logs(store, entries, records)
    def stop_rule(current):
        return stop_rule_records(campaign, current, source=source, operator=operator, robot=robot,
                                 running=running, notes_of=lambda tid: getattr(store.latest(tid), "notes", ""))

    derive = stop_rule if apply_stop_rule else None
    try:
        stored = store.append_many(records, expected_version=expected or None, derive=derive,
                                   submission_id=submission_id)
    except BaseException:
        _remove(copies)
        raise
    return WriteResult(records=stored[:len(records)], not_run=stored[len(records):])


def _copy_logs(store: Store, entries: list[Entry], records: list[Record]) -> list[Path]:
    """Copy each entry's log into the campaign; the new copies (to remove if storing fails)."""
    new: list[Path] = []
    try:
        for e, rec in zip(entries, records):
            if e.log is None:
                continue
            from ..logs.sources import stored_log_files, stored_log_path
            digest, rel, is_new = store.store_log(stored_log_path(e.log), stored_log_files(e.log))
            if is_new:
                new.append(store.folder / rel)
            if digest != getattr(rec, "log_sha256", None):
                raise ValidationError(f"{e.log}: the file changed while it was read; try again")
    except BaseException:
        _remove(new)
        raise
    return new


def _remove(paths: list[Path]) -> None:
    """Remove log copies (files, or folders of a folder log) this write made."""
    for path in paths:
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)


def record_trial(campaign: Campaign, trial_id: str, values: Mapping[str, Any], *, source: str = "hardware",
                 operator: str | None = None, reason: str | None = None, allow_suspicious: bool = False,
                 expected_version: int | None = None, measured: Mapping[str, Any] | None = None,
                 log: str | Path | None = None, window_s: tuple[float, float] | None = None,
                 log_format: str | Path | None = None, submission_id: str | None = None) -> list[Record]:
    """Record one trial (and whatever its stop rule skips); returns the stored records, the trial's first.

    A convenience over :func:`write_entries` for one :class:`Entry`.
    """
    entry = Entry(trial_id, values, measured=measured, log=log, window_s=window_s, log_format=log_format,
                  reason=reason, expected_version=expected_version)
    return write_entries(campaign, [entry], source=source, operator=operator,
                         allow_suspicious=allow_suspicious, submission_id=submission_id).stored


def pending_trials(campaign: Campaign, store: Store) -> list[Trial]:
    """Trials without a record (or offered again: a ``pending`` record), in run order."""
    done = {tid for tid, s in store.current_states().items() if s.status != "pending"}
    return [t for t in sorted(campaign.schedule, key=lambda t: t.order) if t.trial_id not in done]
