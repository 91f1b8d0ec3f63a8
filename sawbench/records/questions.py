"""The questions of one trial at the terminal, each answer checked at once (the interactive walk)."""
from __future__ import annotations

from typing import Callable

from rich.console import Console
from rich.markup import escape

from ..errors import ValidationError
from ..trials.fields import asked_fields
from ..trials.trial import Trial
from .outcome import screen_outcome


def ask_values(row: Trial, ask: Callable[[str], str], console: Console, measured: dict | None
               ) -> tuple[dict[str, str], str | None]:
    """Ask the trial's questions, each answer checked at once: (values, action).

    ``action`` is None when every question was answered (or the trial is aborted:
    values ``{"status": "aborted"}``), else what the operator typed instead: ``quit``,
    ``skip`` or ``again``. A required question is asked until it is answered.
    """
    values: dict[str, str] = {}
    for question in asked_fields(row.test):
        field, text, optional = question.name, question.prompt, question.ask == "optional"
        if field == "angle_error_deg" and values.get("actual_rotation_deg"):
            continue
        while True:
            answer = ask(text).strip()
            low = answer.lower()
            if low in ("quit", "q"):
                return values, "quit"
            if low in ("skip", "again"):
                return values, low
            if low == "abort":
                return {"status": "aborted"}, None
            if answer == "" and optional:
                break
            if answer == "":
                console.print(f"[red]{escape(field)}: an answer is needed ({escape(question.hint or 'see above')}); "
                              "or type skip, abort or quit[/]")
                continue
            try:  # validate this one answer at once
                _check_field(row, {**values, field: answer}, measured)
                values[field] = answer
                break
            except ValidationError as exc:
                console.print(f"[red]{escape(str(exc))}[/]")
    return values, None


def _check_field(trial: Trial, values: dict, measured: dict | None) -> None:
    """Parse and plausibility-check the answers given so far for one trial."""
    try:
        _, sus = screen_outcome(trial, values, measured)
    except ValueError as exc:
        raise ValidationError(str(exc)) from None
    if sus:
        raise ValidationError("suspicious value, check the units: " + "; ".join(sus))


def ask_notes(ask: Callable[[str], str], values: dict[str, str]) -> None:
    """The free-text notes of a trial, into ``values`` (blank: none)."""
    notes = ask("Notes (blank for none)").strip()
    if notes:
        values["notes"] = notes


def report_recorded(console: Console, row: Trial, result) -> None:
    """One line: the trial is stored, and what the stop rule skipped with it."""
    stopped = [r.trial_id for r in result.not_run]
    console.print(f"[green]recorded {escape(row.trial_id)}[/]" + (
        f"; stop rule: {len(stopped)} trial(s) not run" if stopped else ""))
