"""The interactive walk through pending trials (``sawbench record DIR``).

Each answer is validated at once (the same checks as every other entry path) and
stored in its own transaction before the next trial is shown, so leaving with Ctrl-C
loses nothing accepted; the next session resumes at the first pending trial. The stop
rule is applied after every entry, so skipped repeats are never offered.
"""
from __future__ import annotations

from typing import Any, Callable

from rich.console import Console
from rich.markup import escape
from rich.panel import Panel

from ..campaign import Campaign
from ..campaign.sheets import setting_texts
from ..errors import SawbenchError
from ..store import Store
from ..trials.trial import TestName, Trial
from .api import Entry, pending_trials, write_entries
from .controller_change import controller_change, last_recorded
from .device_walk import run_device_trial
from .outcome import parse_log_window
from .questions import ask_notes, ask_values, report_recorded

LOG_PROMPT = "Motor log of the walk, for the energy (a file path; blank for none)"
WINDOW_PROMPT = "Walking window START:END in seconds (blank: from the log's command column)"

#: A device hook: called with a push trial before the questions; returns a
#: :class:`~sawbench.records.device_walk.DeviceOutcome` (what was fired and measured, or
#: that the operator skipped), or plainly the measured fields (or None: none).
DeviceHook = Callable[[Trial], Any]


#: Said once when the walk starts: the answers that are not values.
HOW_TO_STOP = ("At any question: [bold]q[/] stops (every trial recorded so far is kept; run the command again "
               "to resume), [bold]skip[/] leaves the trial pending, [bold]abort[/] records it as aborted. "
               "Ctrl-C stops too.")


def run_session(campaign: Campaign, ask: Callable[[str], str], console: Console | None = None, *,
                operator: str | None = None, device_hook: DeviceHook | None = None,
                limit: int | None = None) -> int:
    """Walk the pending trials in schedule order; returns the number of trials recorded.

    ``ask(prompt) -> answer`` reads one answer (``rich.prompt.Prompt.ask`` at the
    terminal). Answer ``skip`` to leave a trial pending, ``abort`` to record it as
    aborted, ``quit`` to stop. A push trial with ``device_hook`` is fired by the impulse
    applicator (:func:`~sawbench.records.device_walk.run_device_trial`): once, on an
    explicit confirmation, and every fired pull is kept.
    """
    console = console or Console()
    console.print(HOW_TO_STOP)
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
            text = "\n".join(change.lines() + [f"Load controller {change.now} on the robot first."])
            console.print(Panel(escape(text), title=f"[bold]Controller change: now {escape(change.now)}[/]",
                                border_style="magenta", expand=False))
        console.print(Panel("\n".join(setting_texts(row)), title=f"[bold]{escape(row.trial_id)}[/]  "
                            f"(trial {row.order} of {total}, {len(pending)} pending)", expand=False))
        if device_hook and row.test == TestName.PUSH:
            done = run_device_trial(campaign, row, ask, console, device_hook, operator=operator)
            if done == "quit":
                console.print("stopped; resume with the same command")
                break
            if done == "skip":
                console.print("left pending; on to the next trial")
                skipped.add(row.trial_id)
            if done == "recorded":
                recorded, last_here = recorded + 1, row
            continue
        values, action = ask_values(row, ask, console, None)
        if action == "quit":
            console.print("stopped; resume with the same command")
            break
        if action == "skip":
            console.print("left pending; on to the next trial")
            skipped.add(row.trial_id)
            continue
        if action == "again":
            continue
        try:
            log = window = None
            if values.get("status") != "aborted":
                if row.takes_energy:
                    log = ask(LOG_PROMPT).strip() or None
                    window = parse_log_window(ask(WINDOW_PROMPT)) if log else None
                ask_notes(ask, values)
            entry = Entry(row.trial_id, values, log=log, window_s=window)
            result = write_entries(campaign, [entry], operator=operator)
        except SawbenchError as exc:
            console.print(f"[red]{escape(str(exc))}[/]\nlet us take this trial again")
            continue
        recorded += 1
        last_here = row
        report_recorded(console, row, result)
    return recorded
