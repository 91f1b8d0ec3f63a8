"""The interactive walk through pending trials (``sawbench record DIR``).

Each answer is validated at once (the same checks as every other entry path) and
stored in its own transaction before the next trial is shown, so leaving with Ctrl-C
loses nothing accepted; the next session resumes at the first pending trial. The stop
rule is applied after every entry, so skipped repeats are never offered.
"""
from __future__ import annotations

from typing import Callable, Optional

from rich.console import Console
from rich.markup import escape
from rich.panel import Panel

from ..campaign import Campaign
from ..campaign.sheets import setting_texts
from ..errors import SawbenchError, ValidationError
from ..store import Store
from ..trials.fields import asked_fields
from ..trials.trial import Trial
from .api import Entry, pending_trials, write_entries
from .controller_change import controller_change, last_recorded
from .outcome import parse_log_window, screen_outcome

LOG_PROMPT = "Motor log of the walk, for the energy (a file path; blank for none)"
WINDOW_PROMPT = "Walking window START:END in seconds (blank: from the log's command column)"

#: A device hook: called with the trial before the questions, returns measured fields
#: (e.g. the duration timed by the impulse applicator) or None.
DeviceHook = Callable[[Trial], Optional[dict]]


def run_session(campaign: Campaign, ask: Callable[[str], str], console: Console | None = None, *,
                operator: str | None = None, device_hook: DeviceHook | None = None,
                limit: int | None = None) -> int:
    """Walk the pending trials in schedule order; returns the number of trials recorded.

    ``ask(prompt) -> answer`` reads one answer (``rich.prompt.Prompt.ask`` at the
    terminal). Answer ``skip`` to leave a trial pending, ``abort`` to record it as
    aborted, ``quit`` to stop.
    """
    console = console or Console()
    recorded = 0
    skipped: set[str] = set()  # left pending in this session; offered again next time
    last_here: Trial | None = None  # the last trial this walk recorded (the robot ran its controller)
    while limit is None or recorded < limit:
        with Store.open(campaign.path) as store:
            pending = [t for t in pending_trials(campaign, store) if t.trial_id not in skipped]
            latest = last_recorded(campaign, store)
        if not pending:
            console.print("[green]no pending trial left[/]" + (f" ({len(skipped)} skipped in this session)"
                                                               if skipped else ""))
            break
        row = pending[0]
        total = len(campaign.schedule)
        change = controller_change(row, last_here, latest)
        if change is not None:  # compared with what was recorded last, not with the trial before in run order
            console.print(Panel(escape("\n".join(change.lines() + [f"Load controller {change.now} on the robot first."])), title=f"[bold]Controller change: now "
                                f"{escape(change.now)}[/]", border_style="magenta", expand=False))
        console.print(Panel("\n".join(setting_texts(row)), title=f"[bold]{escape(row.trial_id)}[/]  "
                            f"(trial {row.order} of {total}, {len(pending)} pending)", expand=False))
        measured = device_hook(row) if (device_hook and row.test == "push") else None
        values: dict[str, str] = {}
        quit_now = skip = False
        for question in asked_fields(row.test):
            field, text, optional = question.name, question.prompt, question.ask == "optional"
            if field == "angle_error_deg" and values.get("actual_rotation_deg"):
                continue
            while True:
                answer = ask(text).strip()
                low = answer.lower()
                if low in ("quit", "q"):
                    quit_now = True
                    break
                if low == "skip":
                    skip = True
                    break
                if low == "abort":
                    values = {"status": "aborted"}
                    break
                if answer == "" and optional:
                    break
                try:  # validate this one answer at once
                    _check_field(row, {**values, field: answer}, measured)
                    values[field] = answer
                    break
                except ValidationError as exc:
                    console.print(f"[red]{escape(str(exc))}[/]")
            if quit_now or skip or values.get("status") == "aborted":
                break
        if quit_now:
            console.print("stopped; resume with the same command")
            break
        if skip:
            console.print("left pending; on to the next trial")
            skipped.add(row.trial_id)
            continue
        try:
            log = window = None
            if values.get("status") != "aborted":
                if row.takes_energy:
                    log = ask(LOG_PROMPT).strip() or None
                    window = parse_log_window(ask(WINDOW_PROMPT)) if log else None
                notes = ask("Notes (blank for none)").strip()
                if notes:
                    values["notes"] = notes
            entry = Entry(row.trial_id, values, measured=measured, log=log, window_s=window)
            result = write_entries(campaign, [entry], operator=operator)
        except SawbenchError as exc:
            console.print(f"[red]{escape(str(exc))}[/]\nlet us take this trial again")
            continue
        recorded += 1
        last_here = row
        stopped = [r.trial_id for r in result.not_run]
        console.print(f"[green]recorded {escape(row.trial_id)}[/]" + (
            f"; stop rule: {len(stopped)} trial(s) not run" if stopped else ""))
    return recorded


def _check_field(trial: Trial, values: dict, measured: dict | None) -> None:
    """Parse and plausibility-check the answers given so far for one trial."""
    try:
        _, sus = screen_outcome(trial, values, measured)
    except ValueError as exc:
        raise ValidationError(str(exc)) from None
    if sus:
        raise ValidationError("suspicious value, check the units: " + "; ".join(sus))
