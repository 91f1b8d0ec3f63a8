"""One push trial of the interactive walk fired by the impulse applicator (``record DIR --device``).

The robot is pushed at most once per trial, and only on an explicit confirmation (the
device hook asks the operator to type ``fire``; a blank line fires nothing). After the
push the questions are asked, and the whole trial is checked as it would be stored
before anything is written: an incomplete or implausible answer asks the questions
again, for the same push, never a second push. Every pull that was fired is kept: in
the trial's record, or, when no record carries it (the trial was skipped or taken
again, the session stopped, the write failed), as an *orphan pull* in the store with its
time and the applicator's record (:meth:`sawbench.store.Store.add_orphan_pull`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from rich.console import Console
from rich.markup import escape

from ..campaign import Campaign
from ..errors import SawbenchError, ValidationError
from ..store import Store
from ..trials.trial import Trial
from .api import Entry, prepare_entry, write_entries
from .questions import ask_notes, ask_values, report_recorded


@dataclass
class DeviceOutcome:
    """What the device hook did for one trial.

    ``measured``: fields for the trial's record (None: enter it without the device).
    ``pull``: what the applicator fired (its record, seq, boot, ``fired_at``), to keep as an
    orphan pull if no record carries it; None when nothing was fired. ``action``:
    ``record`` (go on to the questions), ``skip`` or ``quit`` (the operator's answer).
    """

    measured: dict | None = None
    pull: dict | None = None
    action: str = "record"


def _as_outcome(value: Any) -> DeviceOutcome:
    if isinstance(value, DeviceOutcome):
        return value
    return DeviceOutcome(measured=dict(value) if value else None)


def keep_orphan(campaign: Campaign, row: Trial, pull: dict | None, reason: str, console: Console) -> None:
    """Store a fired pull no record carries, and say so."""
    if pull is None:
        return
    with Store.open(campaign.path) as store:
        n = store.add_orphan_pull(row.trial_id, pull, reason)
    seq = pull.get("seq")
    console.print(f"[yellow]the push{f' (fire #{seq})' if seq else ''} is kept as orphan pull {n}: "
                  f"{escape(reason)}[/] (list them with `sawbench device pulls {escape(str(campaign.path))}`)")


def run_device_trial(campaign: Campaign, row: Trial, ask: Callable[[str], str], console: Console,
                     hook: Callable[[Trial], Any], *, operator: str | None = None) -> str:
    """Fire ``row`` once through ``hook`` and record it: ``recorded``, ``skip``, ``quit``,
    ``again`` (take it again: a new confirmation fires a new push) or ``failed``."""
    outcome = _as_outcome(hook(row))
    if outcome.action in ("skip", "quit"):
        return outcome.action
    while True:
        values, action = ask_values(row, ask, console, outcome.measured)
        if action is not None:
            why = {"skip": "the trial was left pending", "quit": "the session stopped before the trial was stored",
                   "again": "the trial is taken again"}[action]
            keep_orphan(campaign, row, outcome.pull, why, console)
            return action
        if values.get("status") != "aborted":
            ask_notes(ask, values)
        entry = Entry(row.trial_id, values, measured=outcome.measured)
        try:  # the whole trial, as it would be stored: nothing is written yet
            with Store.open(campaign.path) as store:
                prepare_entry(campaign, entry, store.latest(row.trial_id), operator=operator)
        except ValidationError as exc:
            console.print(f"[red]{escape(str(exc))}[/]\nanswer the questions again (the push is not fired again; "
                          "type 'again' to take the trial again, with a new push)")
            continue
        try:
            result = write_entries(campaign, [entry], operator=operator)
        except SawbenchError as exc:
            console.print(f"[red]{escape(str(exc))}[/]")
            keep_orphan(campaign, row, outcome.pull, f"the trial's record was not stored: {exc}", console)
            return "failed"
        report_recorded(console, row, result)
        return "recorded"
