"""The interactive walk through pending trials (``sawbench record DIR``).

Each answer is validated at once (the same checks as every other entry path) and
stored in its own transaction before the next trial is shown, so leaving with Ctrl-C
loses nothing accepted; the next session resumes at the first pending trial. The stop
rule is applied after every entry, so skipped repeats are never offered.
"""
from __future__ import annotations

from typing import Callable, Optional

from rich.console import Console
from rich.panel import Panel

from ..campaign import Campaign
from ..campaign.sheets import setting_texts
from ..errors import ValidationError
from .api import commit, pending_trials, prepare_record
from .outcome import screen_outcome
from .store import Store

#: What is asked per test: (field, prompt text, optional?)
QUESTIONS = {
    "push": [("fell", "Did it fall? (yes/no)", False), ("steps_taken", "Steps taken (blank if not counted)", True)],
    "rotation": [("actual_rotation_deg", "Actual rotation in degrees, counter-clockwise + (blank to give the error)", True),
                 ("angle_error_deg", "Angle error in degrees (actual - commanded)", True),
                 ("drift_m", "Drift of the furthest foot outside the circle, in metres (0 if inside)", False)],
    "velocity": [("distance_m", "Distance along the command, in metres", False),
                 ("lateral_offset_m", "Sideways offset in metres, left + (blank if not measured)", True)],
}
QUESTIONS["energy"] = QUESTIONS["velocity"]

#: A device hook: called with the trial row before the questions, returns extra fields
#: (e.g. the measured duration from the impulse applicator) or None.
DeviceHook = Callable[[dict], Optional[dict]]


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
    while limit is None or recorded < limit:
        with Store.open(campaign.path) as store:
            pending = [r for r in pending_trials(campaign, store) if r["trial_id"] not in skipped]
        if not pending:
            console.print("[green]no pending trial left[/]" + (f" ({len(skipped)} skipped in this session)"
                                                               if skipped else ""))
            break
        row = pending[0]
        total = len(campaign.schedule)
        console.print(Panel("\n".join(setting_texts(row)), title=f"[bold]{row['trial_id']}[/]  "
                            f"(trial {row['order']} of {total}, {len(pending)} pending)", expand=False))
        extra = device_hook(row) if (device_hook and row["test"] == "push") else None
        values: dict[str, str] = {}
        quit_now = skip = False
        for field, text, optional in QUESTIONS[row["test"]]:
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
                    _check_field(row, {**values, field: answer})
                    values[field] = answer
                    break
                except ValidationError as exc:
                    console.print(f"[red]{exc}[/]")
            if quit_now or skip or values.get("status") == "aborted":
                break
        if quit_now:
            console.print("stopped; resume with the same command")
            break
        if skip:
            console.print("left pending; on to the next trial")
            skipped.add(row["trial_id"])
            continue
        if values.get("status") != "aborted":
            notes = ask("Notes (blank for none)").strip()
            if notes:
                values["notes"] = notes
        with Store.open(campaign.path) as store:
            try:
                rec = prepare_record(campaign, row["trial_id"], values, operator=operator,
                                     current=store.latest(row["trial_id"]), extra=extra)
            except ValidationError as exc:
                console.print(f"[red]{exc}[/]\nlet us take this trial again")
                continue
            stored = commit(campaign, store, [rec], operator=operator)
        recorded += 1
        skipped = [r.trial_id for r in stored[1:]]
        console.print(f"[green]recorded {row['trial_id']}[/]" + (
            f"; stop rule: {len(skipped)} trial(s) not run" if skipped else ""))
    return recorded


def _check_field(row: dict, values: dict) -> None:
    """Parse and plausibility-check the answers given so far for one trial."""
    try:
        _, sus = screen_outcome(row, values)
    except ValueError as exc:
        raise ValidationError(str(exc)) from None
    if sus:
        raise ValidationError("suspicious value, check the units: " + "; ".join(sus))
