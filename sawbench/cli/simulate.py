"""``sawbench simulate``: run protocols or a campaign in MuJoCo and store ``source: sim`` records."""
from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Callable, Iterator, List, Optional

import typer


@contextlib.contextmanager
def progress_bar(enabled: bool = True, label: str = "simulating") -> Iterator["Callable[[int, int], None] | None"]:
    """A rich progress bar on stderr as a ``progress(finished, total)`` callback (None when off)."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn(),
                  console=Console(stderr=True)) as bar:
        task = bar.add_task("trials", total=None)

        def update(finished: int, total: int) -> None:
            bar.update(task, completed=finished, total=total)

        yield update


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` command."""

    @app.command()
    def simulate(
        targets: List[Path] = typer.Argument(..., help="A campaign folder, or protocol YAML files to plan first."),
        robot: Optional[str] = typer.Option(
            None, "--robot", "-r", help="Robot profile name or YAML (default: the campaign's, else default-biped)."),
        controller: Optional[str] = typer.Option(
            None, "--controller", "-c",
            help="Controller spec: a name, module:attr or spec YAML; NAME=SPEC[,NAME=SPEC] for a campaign of "
                 "several controllers (default: the profile's default controller)."),
        out: Optional[Path] = typer.Option(None, "--out", "-o", help="Campaign folder to plan into (protocols only)."),
        workers: int = typer.Option(1, "--workers", "-j", min=1, help="Local worker processes."),
        scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                                help="Dask scheduler address tcp://HOST:PORT (needs sawbench[dask])."),
        seed: Optional[int] = typer.Option(
            None, "--seed", help="Seed of the per-trial variation (default: the campaign's)."),
        video: Optional[str] = typer.Option(None, "--video", metavar="TRIAL_ID",
                                            help="Only render this trial to a video instead of running the schedule."),
        video_out: Optional[Path] = typer.Option(None, "--video-out", help="Video file (.mp4 or .gif)."),
        progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar."),
        check: bool = typer.Option(False, "--check", help="Only check the robot profile and controller(s) "
                                   "(interface, determinism, torque limit per joint, model files); exit 2 on a problem."),
        traces: bool = typer.Option(True, "--traces/--no-traces",
                                    help="Write each trial's trace to traces/<trial_id>.parquet."),
    ):
        """Run a campaign (or protocols) in simulation; records go to the campaign's store.

        Recorded trials are skipped, so running the same command again resumes an
        interrupted run. The stop rule applies as on hardware. Protocols planned here are
        planned for simulation: a push protocol with a `search:` section runs its adaptive
        search instead of its grid (docs/search.md).

        Example: `sawbench simulate protocols/velocity.yaml --robot digit --controller single-contact
        --out out/sim --workers 2`
        """
        from ..sim.runner import simulate_campaign
        from ..sim.targets import campaign_for

        if check:
            from ..sim.setup_check import check_targets
            raise typer.Exit(0 if check_targets(list(targets), robot, controller, typer.echo) else 2)
        campaign_dir = campaign_for(list(targets), out, robot, controller, seed if seed is not None else 0)
        if video is not None:
            from ..outputs import check_output
            from ..sim.video import render_trial_video
            if video_out is not None:  # any other file may be replaced, never one of the campaign's own
                check_output(video_out, overwrite=True)
            info = render_trial_video(campaign_dir, video, video_out, robot=robot, controller=controller, seed=seed)
            typer.echo(f"wrote {info['path']} ({info['frames']} frames, {info['backend']}); trial {info['status']}"
                       + (f": {info['notes']}" if info["notes"] else ""))
            return
        with progress_bar(progress) as bar:
            s = simulate_campaign(campaign_dir, robot=robot, controller=controller, workers=workers,
                                  scheduler=scheduler, progress=bar, seed=seed, traces=traces)
        typer.echo(f"simulated {s.trials_run} trial(s) of {s.trials_planned} in {s.wall_time_s:.1f} s "
                   f"({s.trials_already_recorded} already recorded): {s.done} done ({s.fell} fell), "
                   f"{s.not_run - s.search_not_run} not run by the stop rule, "
                   + (f"{s.search_not_run} search slot(s) not needed (the search stopped early), " if s.search_not_run
                      else "") + f"{s.aborted} aborted")
        for line in s.errors[:10]:
            typer.echo(f"  aborted: {line}")
        typer.echo(f"  records: {Path(s.campaign_dir) / 'store.sqlite'}  "
                   f"(next: sawbench report {s.campaign_dir} --out REPORT_DIR)")
