"""``sawbench report``: metrics, figures, report.html and summary.json for campaigns."""
from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

STEPS = ["loading records", "computing metrics", "writing tables", "drawing figures", "rendering HTML", "done"]


def _formats(values: list[str]) -> tuple[str, ...]:
    from sawbench.errors import ValidationError
    bad = [v for v in values if v not in ("png", "svg")]
    if bad or not values:
        raise ValidationError(f"--figure-format: expected png and/or svg, got {', '.join(bad) or 'nothing'}")
    return tuple(dict.fromkeys(values))


def register(app: typer.Typer) -> None:
    """Add the ``report`` command."""

    @app.command()
    def report(
        campaign_dirs: list[Path] = typer.Argument(..., help="One or more campaign folders, reported together."),
        out: Path = typer.Option(..., "--out", "-o", help="Output folder (created; files in it are replaced)."),
        test: str = typer.Option("welch", "--continuous-test",
                                 help="Test for continuous metrics: welch (Welch's t-test) or mannwhitney."),
        pool_campaigns: bool = typer.Option(False, "--pool-campaigns",
                                            help="Merge one controller's results across campaigns instead of "
                                                 "reporting each campaign separately."),
        robot_mass_kg: float = typer.Option(None, "--robot-mass-kg", min=0.0,
                                            help="Robot mass (kg) for the cost of transport of trials "
                                                 "whose records carry none (hardware); simulated "
                                                 "records keep their own."),
        figure_format: list[str] = typer.Option(["png"], "--figure-format",
                                                help="Figure file formats to write (repeat: png, svg)."),
        svg: bool = typer.Option(False, "--svg", help="Also write every figure as SVG (same as "
                                                      "--figure-format png --figure-format svg)."),
    ):
        """Report on campaigns: report.html, figures/, summary.json and tables/*.csv in OUT; print the verdict.

        Example: `sawbench report out/c --out out/c-report`
        """
        from sawbench.report.build import build_report
        from sawbench.report.render.terminal import print_verdict

        console = Console()
        with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                      console=console, transient=True) as bar:
            task = bar.add_task("report", total=len(STEPS))

            def step(name: str) -> None:
                bar.update(task, description=name, completed=STEPS.index(name) if name in STEPS else 0)

            result = build_report(campaign_dirs, out, continuous_test=test, pool_campaigns=pool_campaigns,
                                  robot_mass_kg=robot_mass_kg,
                                  formats=_formats(list(figure_format) + (["svg"] if svg else [])), progress=step)
        console.print(f"report: {result.html}")
        console.print(f"summary: {result.summary} ({len(result.figures)} figure files, "
                      f"{len(result.warnings)} warnings)")
        print_verdict(result.summary_doc.get("verdict", []), console, result.summary_doc.get("verdict_empty_reason"))
