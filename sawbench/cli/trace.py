"""``sawbench trace``: a simulated trial's trace summarised, drawn to a PNG, exported as MCAP."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    """Add the ``trace`` command."""

    @app.command()
    def trace(campaign_dir: Path = typer.Argument(..., help="Campaign folder (simulated)."),
              trial_id: str = typer.Argument(..., help="Trial id."),
              out: Optional[Path] = typer.Option(
                  None, "--out", "-o", help="PNG of the trial (default: traces/<trial_id>.png in the campaign)."),
              mcap: Optional[Path] = typer.Option(
                  None, "--mcap", help="Also write the trace as MCAP: a .mcap file, or else a rosbag2 folder."),
              overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing --out file."),
              as_json: bool = typer.Option(False, "--json", help="Print the summary as one JSON object."),
              reward: bool = typer.Option(
                  False, "--reward", help="Print the reward audit (Table I terms per phase) instead; no PNG."),
              from_trace: bool = typer.Option(
                  False, "--from-trace", help="--reward from the trace, without running the trial again.")):
        """Summarise a simulated trial from its trace and draw it (base height, tilt, foot contacts,
        motor power, push) to a PNG.

        The trace is `traces/<trial_id>.parquet`, written by `sawbench simulate`; the summary
        gives the duration, whether the robot fell, the energy over the walking window, the
        largest tilt and the push force peak. `--mcap` writes the trace with ROS 2 messages
        (/joint_states, /odom, /tf, /cmd_vel, /push) for Foxglove or `ros2 bag play`.

        `--reward` prints the reward audit instead: the mean of each Table I term and the
        weighted total over the trial and per phase (standing, walking, turning, after a push;
        docs/reward.md, "Reward audit"); with `--json` the audit document. It runs the trial
        again and reads the physics every 20 ms (every term); `--from-trace` reads the trace.

        Example: `sawbench trace out/sim push-default-+x-120N-200ms-r1 --out push.png --mcap push.mcap`
        """
        if reward:
            from ..report.render.reward_audit import audit_trial, format_audit

            if from_trace:
                audit = audit_trial(campaign_dir, trial_id)
            else:
                from ..envs.audit import replay_audit

                audit = replay_audit(campaign_dir, trial_id)
            for line in ([json.dumps(audit)] if as_json else format_audit(audit)):
                typer.echo(line)
            return
        from ..outputs import check_output
        from ..sim.trace import export_trace_mcap, load_trial_trace, trace_path
        from ..sim.trace_plot import write_trace_png
        from ..sim.trace_summary import format_summary, summarize_trace

        tr = load_trial_trace(campaign_dir, trial_id)
        summary = summarize_trace(tr)
        png = trace_path(campaign_dir, trial_id).with_suffix(".png") if out is None else check_output(
            out, overwrite=overwrite)
        write_trace_png(tr, png)
        written = [str(png)]
        if mcap is not None:
            written.append(str(export_trace_mcap(tr, mcap)))
        if as_json:
            typer.echo(json.dumps({**summary, "written": written}))
            return
        for line in format_summary(summary):
            typer.echo(line)
        typer.echo("  wrote         " + ", ".join(written))
