"""``sawbench validate``: check protocol files."""
from __future__ import annotations

from pathlib import Path
from typing import List

import typer

from ..campaign.schedule import MAX_TRIALS, check_trial_count, plans_search
from ..errors import SawbenchError, ValidationError
from ..protocols import load_protocol


def register(app: typer.Typer) -> None:
    """Add the ``validate`` command."""

    @app.command()
    def validate(files: List[Path] = typer.Argument(..., help="Protocol YAML files (or training recipes, reward specs)."),
                 max_trials: int = typer.Option(MAX_TRIALS, "--max-trials", min=1,
                                                help="Refuse a protocol of more trials per controller.")):
        """Check protocol files; print every problem with file, line and field (exit 2 if any).

        Each good file is listed with the trials it plans per controller.

        Example: `sawbench validate protocols/push.yaml`
        """
        failures = []
        for f in files:
            try:
                from ..reward import document_kind, load_recipe, load_reward_spec  # scipy: only when validating
                kind = document_kind(f)
                if kind is not None:  # a training recipe or a reward spec (docs/reward.md)
                    doc = load_recipe(f) if kind == "recipe" else load_reward_spec(f)
                    typer.echo(f"{f}: ok ({'training recipe' if kind == 'recipe' else 'reward spec'} {doc.name!r})")
                    continue
                p = load_protocol(f)
                n = check_trial_count([p], 1, max_trials)
                searched = plans_search(p, simulation=True)
                sim = f"; in simulation the search: at most {check_trial_count([p], 1, max_trials, simulation=True):,}" \
                    if searched else ""
                typer.echo(f"{f}: ok ({p.test} protocol {p.name!r}, {n:,} trials per controller"
                           f"{' on hardware (the grid)' if searched else ''}{sim})")
            except SawbenchError as exc:
                failures.append(f"{f}: {exc}" if not str(exc).startswith(str(f)) else str(exc))
        if failures:
            raise ValidationError("\n".join(failures))
