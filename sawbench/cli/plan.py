"""``sawbench plan``: protocols x controllers -> campaign folder."""
from __future__ import annotations

import shlex
from pathlib import Path
from typing import List, Optional

import typer

from ..campaign import plan_campaign
from ..campaign.sheets import RUN_ORDER_SHEET
from ..campaign.schedule import MAX_TRIALS, plans_search
from ..trials.trial import TestName


def register(app: typer.Typer) -> None:
    """Add the ``plan`` command."""

    @app.command()
    def plan(
        protocols: List[Path] = typer.Argument(..., help="Protocol YAML files (see protocols/)."),
        controller: List[str] = typer.Option(..., "--controller", "-c", help="Controller name; repeat for several."),
        out: Path = typer.Option(..., "--out", "-o", help="Campaign folder to write."),
        seed: int = typer.Option(0, help="Seed for random order and simulation variation."),
        robot: Optional[str] = typer.Option(None, help="Robot name, recorded in campaign.yaml."),
        operator: Optional[str] = typer.Option(None, help="Operator name, the default for records."),
        force: bool = typer.Option(False, "--force", help="Replace an existing campaign folder."),
        max_trials: int = typer.Option(MAX_TRIALS, "--max-trials", min=1,
                                       help="Refuse a campaign of more trials (counted before planning)."),
        sim: bool = typer.Option(False, "--sim", help="Plan for simulation: a push protocol with a `search:` "
                                 "section plans adaptive search slots instead of its grid (run with `sawbench "
                                 "simulate`)."),
    ):
        """Plan a campaign: schedule, printable trial sheets, results template and empty store.

        Example: `sawbench plan protocols/push.yaml --controller a --controller b --out out/c`
        """
        c = plan_campaign(protocols, controller, out, seed=seed, robot=robot, operator=operator, force=force,
                          max_trials=max_trials, simulation=sim)
        counts: dict[str, int] = {}
        for r in c.schedule:
            counts[r.test] = counts.get(r.test, 0) + 1
        typer.echo(f"planned campaign {c.campaign_id} in {out}: {len(c.schedule)} trials ("
                   + ", ".join(f"{k} {v}" for k, v in counts.items()) + ")")
        for line in energy_lines(c.schedule):
            typer.echo(line)
        typer.echo(f"  schedule: {out / 'schedule.csv'}\n  sheets:   {out / 'sheets'}\n  results:  {out / 'results.csv'}")
        for line in search_notes(c, sim):
            typer.echo(line)
        if sim:
            typer.echo(f"next: sawbench simulate {shlex.quote(str(out))}")
        else:
            typer.echo("\n".join(next_steps(out, len(c.controllers))))


def energy_lines(schedule) -> list[str]:
    """What ``plan`` says about the energy measurement: how many walks measure it, and that each needs its
    motor log (none when no protocol measures energy)."""
    walks = [t for t in schedule if t.takes_energy]
    if not walks:
        return []
    shared = sum(t.test == TestName.VELOCITY for t in walks)
    kind = ("velocity walks" if shared == len(walks) else "energy walks" if not shared
            else f"{shared} velocity and {len(walks) - shared} energy walks")
    return [f"  energy:   measured on {len(walks)} {kind}, each from its motor log",
            "            (the form's motor-log upload, or `sawbench record --log FILE`)"]


def search_notes(campaign, simulation: bool) -> list[str]:
    """What ``plan`` says about push protocols with a ``search:`` section (simulation only)."""
    names = [n for n, p in campaign.protocols.items() if plans_search(p, simulation=True)]
    if not names:
        return []
    which = ", ".join(names)
    if simulation:
        return [f"note: {which}: planned as adaptive search slots (forces chosen when simulated); "
                "run them with `sawbench simulate`"]
    return [f"note: {which}: the search: section applies to simulation only; the grid is planned for the "
            "robot (plan with --sim, or `sawbench simulate PROTOCOL --out DIR`, to search)"]


def next_steps(out: Path, n_controllers: int) -> list[str]:
    """The lines ``plan`` ends with: which sheet to print and the command to run next
    (the browser forms when the serve extra is installed, else ``record``)."""
    import importlib.util

    folder = shlex.quote(str(out))
    lines = [f"next: print the sheets in {out / 'sheets'}"
             + (f" ({RUN_ORDER_SHEET}: every trial in the order to run it)" if n_controllers > 1 else "")
             + ", then enter the results"]
    if importlib.util.find_spec("fastapi") is not None:
        lines += ["in the browser of a tablet or phone on the lab network (it prints the address to open):",
                  f"  sawbench serve {folder} --host 0.0.0.0", "or at this terminal:"]
    else:
        lines += ["at this terminal:"]
    return lines + [f"  sawbench record {folder}"]
