"""The impulse applicator in the interactive push session (``sawbench record DIR --device PORT``).

For each push trial the session shows the setting; this hook sets the trial's duration
on the device, waits for the operator to confirm that the weight is hung and the rope
rigged, tares the load cell, arms, fires, and returns the fire's record fields
(:meth:`~sawbench.device.results.FireResult.record_fields`): always the commanded
duration and the MCU's edge interval; the measured duration, peak and mean force,
onset, end and impulse only from a live, calibrated, tared load cell with the output
read-back confirmed, otherwise ``not_measured_reason``.

One serial connection is kept for the whole session: opening the port resets an Uno.
"""
from __future__ import annotations

from typing import Callable

from rich.console import Console

from .client import ImpulseApplicator


def device_hook(port: str, ask: Callable[[str], str] | None = None, console: Console | None = None,
                applicator: ImpulseApplicator | None = None) -> Callable[[dict], dict | None]:
    """A hook for :func:`sawbench.records.session.run_session` that fires each push.

    The serial connection is opened once and kept for the session. Device errors
    (timeout, unplugged, garbled line) propagate as :class:`~sawbench.device.DeviceError`
    and nothing is recorded for the trial.
    """
    console = console or Console()
    if ask is None:
        from rich.prompt import Prompt

        def ask(q: str) -> str:
            return Prompt.ask(q, console=console, default="")
    dev = applicator or ImpulseApplicator.open(port)

    def hook(row: "Trial") -> dict | None:
        duration_ms = int(round(row.duration_ms))
        dev.set_duration(duration_ms)
        answer = ask(f"Applicator set to {duration_ms} ms. Rig the rope and hang the weight, then press Enter "
                     "to fire (or type 'manual' to enter without the device)").strip().lower()
        if answer == "manual":
            return None
        result = dev.fire(duration_ms, arm=True)
        console.print(result.summary(), markup=False)
        if not result.measured:
            console.print(f"[yellow]recorded without load-cell values: {result.not_measured_reason}[/yellow]")
        return result.record_fields()

    hook.applicator = dev  # type: ignore[attr-defined]
    return hook
