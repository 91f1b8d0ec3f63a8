"""The impulse applicator in the interactive push session (``sawbench record DIR --device PORT``).

For each push trial the session shows the setting; this hook sets the trial's duration
on the device, waits for the operator to confirm that the weight is hung and the rope
rigged, arms, fires, and returns the device's measured timing, which is stored with
the trial's record (``measured_duration_ms``, and ``measured_force_n`` with a load cell).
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

    def hook(row: dict) -> dict | None:
        duration_ms = int(round(float(row["duration_ms"])))
        dev.set_duration(duration_ms)
        answer = ask(f"Applicator set to {duration_ms} ms. Rig the rope and hang the weight, then press Enter "
                     "to fire (or type 'manual' to enter without the device)").strip().lower()
        if answer == "manual":
            return None
        result = dev.fire(duration_ms, arm=True)
        fields = result.record_fields()
        console.print(f"fired: {fields['measured_duration_ms']:.2f} ms measured"
                      + (f", peak {fields['measured_force_n']:.1f} N" if "measured_force_n" in fields else ""))
        return fields

    hook.applicator = dev  # type: ignore[attr-defined]
    return hook
