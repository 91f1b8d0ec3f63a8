"""``sawbench record``: put measurements into a campaign's store."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.prompt import Prompt

from ..campaign import load_campaign
from ..errors import ValidationError
from ..records import import_results, record_trial
from ..records.outcome import parse_log_window


def _parse_sets(sets: list[str]) -> dict[str, str]:
    values = {}
    for s in sets:
        if "=" not in s:
            raise ValidationError(f"--set {s!r}: expected FIELD=VALUE, e.g. --set fell=false")
        k, v = s.split("=", 1)
        values[k.strip()] = v.strip()
    return values


def _print_stored(stored) -> None:
    first, rest = stored[0], stored[1:]
    typer.echo(f"recorded {first.trial_id} (version {first.version}, {first.status})")
    for r in rest:
        typer.echo(f"  not run: {r.trial_id} ({r.notes})")


def _print_measured(rec) -> None:
    """What the log gave, one line per outcome."""
    if getattr(rec, "positive_work_j", None) is not None and getattr(rec, "work_definition", None):
        typer.echo(f"energy: {rec.positive_work_j:.1f} J ({rec.work_definition}) over "
                   f"{rec.window_s[0]:.2f}-{rec.window_s[1]:.2f} s")
    method = getattr(rec, "log_method", None) or ""
    for name, unit in (("distance_m", "m"), ("lateral_offset_m", "m"), ("actual_rotation_deg", "deg"),
                       ("drift_m", "m")):
        value = getattr(rec, name, None)
        if value is not None and name in method:  # measured from the log (a typed value within tolerance stays)
            typer.echo(f"{name}: {value:.3f} {unit}")


def register(app: typer.Typer) -> None:
    """Add the ``record`` command."""

    @app.command()
    def record(
        campaign_dir: Path = typer.Argument(..., help="Campaign folder made by `sawbench plan`."),
        trial: Optional[str] = typer.Option(None, "--trial", "-t", help="Trial id (see schedule.csv)."),
        set_: List[str] = typer.Option([], "--set", help="FIELD=VALUE of the outcome; repeat for several."),
        import_: Optional[Path] = typer.Option(None, "--import", help="Import a filled results.csv (all or nothing)."),
        log: Optional[Path] = typer.Option(
            None, "--log", help="Log of the trial: motor log (CSV/Parquet/roadrunner) for energy, a ROS bag, "
                                "rosbag2 folder or MCAP file (energy, and with a pose source rotation, distance, "
                                "drift), or a mocap CSV."),
        log_format: Optional[Path] = typer.Option(None, "--log-format",
                                                  help="YAML: the log's layout, topic map and pose source."),
        window: Optional[str] = typer.Option(None, "--window",
                                             help="Command window START_S:END_S of the log (default: its command)."),
        device: Optional[str] = typer.Option(None, "--device", help="Serial port of the impulse applicator."),
        reason: Optional[str] = typer.Option(None, "--reason", help="Why a recorded trial is corrected."),
        operator: Optional[str] = typer.Option(None, "--operator", help="Who measured."),
        allow_suspicious: bool = typer.Option(False, "--allow-suspicious",
                                              help="Keep values that look like unit slips, flagged in notes."),
    ):
        """Record trial outcomes: one trial with --set, a filled CSV with --import, outcomes measured
        from a --log, or (with no option) an interactive walk through the pending trials.

        Examples:

        `sawbench record out/c --trial push-a-+x-79N-200ms-r1 --set fell=false`

        `sawbench record out/c --import out/c/results.csv`

        `sawbench record out/c --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10.4 --log walk.csv`

        `sawbench record out/c --trial rotation-a-0.5rads-5s-r1 --log run.mcap --log-format topics.yaml`

        `sawbench record out/c` (interactive; q or Ctrl-C to leave, run again to resume)
        """
        if (window or log_format) and not log:
            raise ValidationError("--window and --log-format go with --log FILE")
        if device and (trial or import_):
            raise ValidationError("--device is used by the interactive session (sawbench record DIR --device PORT); "
                                  "with --trial, give the measured values with --set measured_duration_ms=...")
        if import_ is not None and (trial or set_ or log):
            raise ValidationError("--import records a whole CSV; it does not go with --trial, --set or --log")
        campaign = load_campaign(campaign_dir)
        if import_ is not None:
            result = import_results(campaign, import_, operator=operator, allow_suspicious=allow_suspicious,
                                    reason=reason)
            typer.echo(result.summary(import_, campaign_dir))
            return
        if trial is None:
            if set_ or log:
                raise ValidationError("--set and --log need --trial ID")
            from ..records.session import run_session
            hook = None
            console = Console()

            def ask(q: str) -> str:
                try:
                    return Prompt.ask(escape(q), console=console)
                except EOFError:  # the input ended (a pipe, Ctrl-D): stop, as 'quit' does
                    return "quit"
            if device:
                from ..device.record_hook import device_hook
                hook = device_hook(device, ask=ask, console=console)
            n = run_session(campaign, ask, console, operator=operator, device_hook=hook)
            typer.echo(f"recorded {n} trial(s)")
            return
        values = _parse_sets(set_)
        stored = record_trial(campaign, trial, values, operator=operator, reason=reason,
                              allow_suspicious=allow_suspicious, log=log, window_s=parse_log_window(window, "--window"),
                              log_format=log_format)
        if log is not None:
            _print_measured(stored[0])
        _print_stored(stored)
