"""``sawbench simulate``: run protocols or a campaign in MuJoCo and store ``source: sim`` records."""
from __future__ import annotations

import contextlib
import sys
import time
from pathlib import Path
from typing import Callable, Iterator, List, Optional

import typer


#: Shortest time between two progress lines written to a log (s).
LINE_EVERY_S = 10.0


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds // 60 % 60:02d} min"


class ProgressLines:
    """Progress as lines of text, for a log that is not a terminal: one at the start, then one
    each time another 5 % of the trials finished (at most every :data:`LINE_EVERY_S`
    seconds), and one at the end."""

    def __init__(self, stream, label: str = "simulating", clock=time.monotonic):
        self.stream, self.label, self.clock = stream, label, clock
        self.started = self.last_time = None
        self.last_step = -1

    def __call__(self, finished: int, total: int) -> None:
        now = self.clock()
        if self.started is None:
            self.started = now
        step = (20 * finished // total) if total else 20
        first, last = self.last_time is None, finished >= total
        if not (first or last or (step > self.last_step and now - self.last_time >= LINE_EVERY_S)):
            return
        if last and self.last_step == 21:
            return  # the end was already written
        elapsed = now - self.started
        text = f"{self.label}: {finished}/{total} trials"
        if total:
            text += f" ({100 * finished // total} %)"
        text += f", {_clock(elapsed)} elapsed"
        if 0 < finished < total:
            text += f", about {_clock(elapsed * (total - finished) / finished)} left"
        print(text, file=self.stream, flush=True)
        self.last_time, self.last_step = now, 21 if last else step


@contextlib.contextmanager
def progress_bar(enabled: bool = True, label: str = "simulating") -> Iterator["Callable[[int, int], None] | None"]:
    """Progress as a ``progress(finished, total)`` callback (None when off).

    A rich bar on stderr when stderr is a terminal; progress lines (:class:`ProgressLines`)
    on stdout when stdout is not a terminal (a log: ``sawbench demo > demo.log``), and on
    stderr when neither is.
    """
    if not enabled:
        yield None
        return
    callbacks: list = []
    bar_on = sys.stderr.isatty()
    if not sys.stdout.isatty():
        callbacks.append(ProgressLines(sys.stdout, label))
    elif not bar_on:
        callbacks.append(ProgressLines(sys.stderr, label))
    with contextlib.ExitStack() as stack:
        if bar_on:
            callbacks.append(stack.enter_context(_rich_bar(label)))

        def update(finished: int, total: int) -> None:
            for callback in callbacks:
                callback(finished, total)

        yield update


@contextlib.contextmanager
def _rich_bar(label: str):
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn(),
                  console=Console(stderr=True)) as bar:
        task = bar.add_task("trials", total=None)

        def update(finished: int, total: int) -> None:
            bar.update(task, completed=finished, total=total)

        yield update


def _show_help(ctx: typer.Context, value: bool) -> None:
    if value:
        typer.echo(ctx.get_help(), color=ctx.color)
        raise typer.Exit()


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` command."""

    @app.command(add_help_option=False)
    def simulate(
        targets: List[Path] = typer.Argument(..., metavar="TARGET",
                                             help="A campaign folder, or protocol YAML files to plan first."),
        robot: Optional[str] = typer.Option(
            None, "--robot", "-r", metavar="PROFILE",
            help="Robot profile name or YAML (default: the campaign's, else default-biped)."),
        controller: Optional[str] = typer.Option(
            None, "--controller", "-c", metavar="SPEC",
            help="A name, module:attr or spec YAML; NAME=SPEC[,NAME=SPEC] for a campaign of several "
                 "controllers (default: the profile's default controller)."),
        out: Optional[Path] = typer.Option(None, "--out", "-o", metavar="DIR",
                                           help="Campaign folder to plan into (protocols only)."),
        workers: int = typer.Option(1, "--workers", "-j", min=1, metavar="N", help="Local worker processes."),
        batch: Optional[int] = typer.Option(
            None, "--batch", "-b", min=1, metavar="B",
            help="Trials each worker advances together, one policy call for all (default: the robot "
                 "profile's, 16 for Digit and the T1; 1 runs one trial at a time)."),
        scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS",
                                                help="Dask scheduler tcp://HOST:PORT (needs sawbench[dask])."),
        seed: Optional[int] = typer.Option(
            None, "--seed", metavar="N", help="Seed of the per-trial variation (default: the campaign's)."),
        video: Optional[str] = typer.Option(None, "--video", metavar="TRIAL_ID",
                                            help="Only render this trial to a video instead of running the schedule."),
        video_out: Optional[Path] = typer.Option(None, "--video-out", metavar="FILE", help="Video file (.mp4 or .gif)."),
        progress: bool = typer.Option(True, "--progress/--no-progress", metavar="",
                                      help="Show progress (a bar, or lines in a log)."),
        check: bool = typer.Option(False, "--check", metavar="", help="Only check the robot profile and "
                                   "controller(s) (interface, determinism, torque limits, model files); "
                                   "exit 2 on a problem."),
        traces: bool = typer.Option(True, "--traces/--no-traces", metavar="",
                                    help="Write each trial's trace to traces/TRIAL_ID.parquet."),
        _help: bool = typer.Option(False, "--help", metavar="", is_eager=True, expose_value=False,
                                   callback=_show_help, help="Show this message and exit."),
    ):
        """Run a campaign (or protocols) in simulation; records go to the campaign's store.

        Recorded trials are skipped, so running the same command again resumes an
        interrupted run. The stop rule applies as on hardware. Protocols planned here are
        planned for simulation: a push protocol with a `search:` section runs its adaptive
        search instead of its grid (docs/search.md).

        Example:
        `sawbench simulate protocols/velocity.yaml -r digit -c single-contact -o out/sim -j 2`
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
                                  scheduler=scheduler, progress=bar, seed=seed, traces=traces, batch=batch)
        batched = f", {s.batch} at a time per worker" if s.batch > 1 else ""
        typer.echo(f"simulated {s.trials_run} trial(s) of {s.trials_planned} in {s.wall_time_s:.1f} s{batched} "
                   f"({s.trials_already_recorded} already recorded): {s.done} done ({s.fell} fell), "
                   f"{s.not_run - s.search_not_run} not run by the stop rule, "
                   + (f"{s.search_not_run} search slot(s) not needed (the search stopped early), " if s.search_not_run
                      else "") + f"{s.aborted} aborted")
        for line in s.errors[:10]:
            typer.echo(f"  aborted: {line}")
        typer.echo(f"  records: {Path(s.campaign_dir) / 'store.sqlite'}  "
                   f"(next: sawbench report {s.campaign_dir} --out REPORT_DIR)")
