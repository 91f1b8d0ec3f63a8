"""The impulse applicator in the interactive push session (``sawbench record DIR --device PORT``).

For each push trial the session shows the setting; this hook sets the trial's duration
on the device and waits until the operator types ``fire`` (the weight hung, the rope
rigged, the area clear). Nothing else fires: a blank line, a stray Enter, any other word
asks again. Then it tares the load cell, arms, fires once and returns a
:class:`~sawbench.records.device_walk.DeviceOutcome`: the fire's record fields
(:meth:`~sawbench.device.results.FireResult.record_fields`: always the commanded
duration and the MCU's edge interval; the measured duration, peak and mean force,
onset, end and impulse only from a live, calibrated, tared load cell with the output
read-back confirmed, otherwise ``not_measured_reason``) and the pull itself, which the
session keeps as an orphan pull if no record ends up carrying it.

A pull the device fired but whose record was lost (a reset, an unreadable record) is
returned with what is known and ``not_measured_reason`` saying why. An error before
the fire (the key OFF, the e-stop, a timeout) fires nothing: it is shown and the
operator is asked again. One serial connection is kept for the whole session:
opening the port resets an Uno.
"""
from __future__ import annotations

import dataclasses
from datetime import datetime, timezone
from typing import Callable

from rich.console import Console
from rich.markup import escape

from ..records.device_walk import DeviceOutcome
from .client import ImpulseApplicator
from .errors import DeviceDisconnected, DeviceError, FireAborted, PullNotRecorded

FIRE_PROMPT = ("Applicator set to {ms} ms. Rig the rope and hang the weight; type 'fire' to push the robot "
               "('manual': enter without the device, 'skip', 'quit')")


def _pull_of(result, fired_at: str) -> dict:
    """What is kept of a fired pull: the push record's fields and the device's whole record."""
    return {"seq": result.seq, "boot": result.boot, "requested_ms": result.requested_ms, "fired_at": fired_at,
            "record": result.record_fields(), "device": dataclasses.asdict(result)}


def device_hook(port: str, ask: Callable[[str], str] | None = None, console: Console | None = None,
                applicator: ImpulseApplicator | None = None) -> Callable[[object], DeviceOutcome]:
    """A hook for :func:`sawbench.records.session.run_session` that fires each push once, on ``fire``.

    The serial connection is opened once and kept for the session. Losing the device
    (unplugged) propagates as :class:`~sawbench.device.DeviceDisconnected` after the pull,
    if any, has been handed back.
    """
    console = console or Console()
    if ask is None:
        from rich.prompt import Prompt

        def ask(q: str) -> str:
            return Prompt.ask(escape(q), console=console)

    def noise(message: str) -> None:
        console.print(f"[yellow]{escape(message)}[/]")
    dev = applicator or ImpulseApplicator.open(port, on_noise=noise)

    def hook(row) -> DeviceOutcome:
        duration_ms = int(round(row.duration_ms))
        while True:
            answer = ask(FIRE_PROMPT.format(ms=duration_ms)).strip().lower()
            if answer == "manual":
                return DeviceOutcome(None)
            if answer in ("skip", "quit", "q"):
                return DeviceOutcome(None, action="quit" if answer == "q" else answer)
            if answer != "fire":
                console.print("[yellow]nothing fired: type 'fire' to push the robot[/]")
                continue
            fired_at = datetime.now(timezone.utc).isoformat(timespec="milliseconds")
            try:
                result = dev.fire(duration_ms, arm=True)
            except FireAborted as exc:
                result = exc.result
                console.print(f"[red]{escape(str(exc))}[/]: record the trial as aborted ('abort'), or take it "
                              "again ('again')")
            except PullNotRecorded as exc:
                pull = dict(exc.pull, fired_at=exc.pull.get("fired_at") or fired_at)
                console.print(f"[red]{escape(str(exc))}[/]")
                measured = {"commanded_duration_ms": float(pull.get("requested_ms") or duration_ms),
                            "not_measured_reason": f"the applicator's record of this pull was lost: {exc}"}
                return DeviceOutcome(measured, pull=dict(pull, record=measured))
            except DeviceDisconnected:
                raise
            except DeviceError as exc:  # refused or unanswered before the FIRE: nothing was pushed
                console.print(f"[red]{escape(str(exc))}[/]\nnothing fired; fix it and type 'fire' again")
                continue
            console.print(result.summary(), markup=False)
            if not result.measured:
                console.print(f"[yellow]recorded without load-cell values: {escape(str(result.not_measured_reason))}"
                              "[/]")
            return DeviceOutcome(result.record_fields(), pull=_pull_of(result, fired_at))

    hook.applicator = dev  # type: ignore[attr-defined]
    return hook
