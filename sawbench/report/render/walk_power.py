"""The paper's power figure: motor power against time over the 1 m/s x 10 s walks.

"Approximation of power consumption for a commanded run of 1 m/s for 10 seconds;
policies start in standing mode, and end in standing mode." Per controller (and
source), the mean over trials of the total motor power with a band of one sample
standard deviation, on a common time grid whose zero is the start of the walk.

Where traces come from is pluggable: a *trace source* is a callable taking one walk
record (a row of the records frame) and the campaign folder, and returning a
:class:`PowerTrace` or None. :data:`TRACE_SOURCES` holds :func:`hardware_log_trace`,
which reads the copy of the motor log a hardware walk record names in ``log_file``
(``logs/<sha256>.<ext>`` inside the campaign folder) with :mod:`sawbench.logs`, and
:func:`sim_trace_power`, which reads a simulated walk's trace (``traces/<trial_id>.parquet``,
:mod:`sawbench.sim.trace`); another source appends here.

Power per motor is p_j = tau_j * omega_j (:meth:`sawbench.logs.MotorLog.power`); the
total follows the record's work definition, so the area under a trace over the walk
is the trial's work: sum_j max(p_j, 0) for ``positive_per_joint`` (the paper's),
sum_j p_j for ``net``, sum_j |p_j| for ``absolute``. Traces are resampled onto the
grid by linear interpolation, the same piecewise-linear power the work integral
uses (:mod:`sawbench.logs.work`).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from sawbench.errors import SawbenchError
from sawbench.report.metrics.frame import RUN
from sawbench.trials.trial import WALK_TESTS, TestName

#: Longest grid of a figure (points); the step is the median sample step of the traces.
MAX_GRID_POINTS = 2000


@dataclass(frozen=True)
class PowerTrace:
    """Total motor power of one walk trial; ``time_s`` is 0 at the start of the walk."""

    trial_id: str
    controller: str
    source: str
    time_s: np.ndarray
    power_w: np.ndarray
    walk_s: tuple[float, float]  # (0, duration of the walk) on the same clock


def total_power(per_motor_w: np.ndarray, definition: str = "positive_per_joint") -> np.ndarray:
    """Sum over motors (columns) of per-motor power, as the work definition counts it."""
    p = np.asarray(per_motor_w, dtype=float)
    p = p[:, None] if p.ndim == 1 else p
    if definition == "positive_per_joint":
        return np.maximum(p, 0.0).sum(axis=1)
    if definition == "absolute":
        return np.abs(p).sum(axis=1)
    if definition == "net":
        return p.sum(axis=1)
    raise SawbenchError(f"unknown work definition {definition!r}")


def _walk_window(row, log) -> tuple[float, float]:
    """The walk's window in the log's seconds: the record's, else the command channel's."""
    window = row.get("window_s")
    if isinstance(window, str):  # as the store hands nested arrays back: JSON text
        import json
        window = json.loads(window)
    if window is not None and not (isinstance(window, float) and np.isnan(window)):
        return float(window[0]), float(window[1])
    return log.walking_window()


def hardware_log_trace(row, campaign_dir: Path | None) -> PowerTrace | None:
    """The power trace of a hardware walk from the motor log copy its record names, or None."""
    log_file = row.get("log_file")
    if row.get("source") != "hardware" or campaign_dir is None or not isinstance(log_file, str) or not log_file:
        return None
    from sawbench.logs import read_log

    path = Path(campaign_dir) / log_file
    log = read_log(path)
    start, end = _walk_window(row, log)
    definition = row.get("work_definition")
    definition = definition if isinstance(definition, str) else "positive_per_joint"
    return PowerTrace(trial_id=str(row["trial_id"]), controller=str(row["controller"]), source="hardware",
                      time_s=np.asarray(log.time_s, dtype=float) - start,
                      power_w=total_power(log.power(), definition), walk_s=(0.0, end - start))


def sim_trace_power(row, campaign_dir: Path | None) -> PowerTrace | None:
    """The power trace of a simulated walk from its trace (``traces/<trial_id>.parquet``), or None."""
    if row.get("source") != "sim" or campaign_dir is None:
        return None
    from sawbench.sim.trace import load_trial_trace, trace_path

    if not trace_path(campaign_dir, str(row["trial_id"])).exists():
        return None
    log = load_trial_trace(campaign_dir, str(row["trial_id"])).motor_log()
    start, end = _walk_window(row, log)
    definition = row.get("work_definition")
    definition = definition if isinstance(definition, str) else "positive_per_joint"
    return PowerTrace(trial_id=str(row["trial_id"]), controller=str(row["controller"]), source="sim",
                      time_s=np.asarray(log.time_s, dtype=float) - start,
                      power_w=total_power(log.power(), definition), walk_s=(0.0, end - start))


#: Where power traces come from, tried in order for each walk record.
TRACE_SOURCES: list[Callable[[dict, Path | None], PowerTrace | None]] = [hardware_log_trace, sim_trace_power]


@dataclass
class PowerTraces:
    """The traces found for the walks of a report, and why the other walks have none."""

    traces: list[PowerTrace]
    walks: int  # run walk trials that measured energy
    unreadable: list[str]  # "trial: reason" for logs that could not be read

    def __bool__(self) -> bool:
        return bool(self.traces)


def _energy_walks(records: pd.DataFrame) -> pd.DataFrame:
    if records.empty or "test" not in records:
        return records.iloc[0:0]
    walk = records["test"].isin(WALK_TESTS)
    measured = records["test"].eq(TestName.ENERGY)
    if "positive_work_j" in records:
        measured = measured | pd.to_numeric(records["positive_work_j"], errors="coerce").notna()
    return records[walk & measured & records["status"].astype(str).eq(RUN)]


def walk_power_traces(records: pd.DataFrame, campaign_dirs: dict[str, Path] | None = None,
                      sources=None) -> PowerTraces:
    """Power traces of the run walks in ``records`` that measured energy.

    ``campaign_dirs`` maps campaign ids to their folders (log copies are relative to
    them); ``sources`` overrides :data:`TRACE_SOURCES`. A log that cannot be read is
    listed in ``unreadable`` with the reason, never silently dropped.
    """
    sources = TRACE_SOURCES if sources is None else sources
    dirs = campaign_dirs or {}
    walks = _energy_walks(records)
    traces, unreadable = [], []
    for row in walks.to_dict("records"):
        folder = dirs.get(str(row.get("campaign_id")))
        for source in sources:
            try:
                trace = source(row, folder)
            except (SawbenchError, OSError, ValueError) as exc:
                unreadable.append(f"{row['trial_id']}: {exc}")
                break
            if trace is not None:
                traces.append(trace)
                break
    return PowerTraces(traces=traces, walks=len(walks), unreadable=unreadable)


def mean_band(traces: list[PowerTrace], step_s: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(grid, mean, std) of traces resampled onto a common grid.

    The grid covers the time every trace covers (latest start to earliest end) in steps
    of ``step_s`` (default: the median sample step, coarsened to at most
    :data:`MAX_GRID_POINTS` points). ``std`` is the sample std (ddof=1), NaN for one trace.
    """
    if not traces:
        raise ValueError("no trace to average")
    lo = max(float(t.time_s[0]) for t in traces)
    hi = min(float(t.time_s[-1]) for t in traces)
    if not hi > lo:
        raise ValueError("the traces share no stretch of time")
    if step_s is None:
        step_s = float(np.median(np.concatenate([np.diff(t.time_s) for t in traces])))
    step_s = max(step_s, (hi - lo) / (MAX_GRID_POINTS - 1))
    grid = np.linspace(lo, hi, int(np.floor((hi - lo) / step_s + 1e-9)) + 1)
    stack = np.vstack([np.interp(grid, t.time_s, t.power_w) for t in traces])
    std = stack.std(axis=0, ddof=1) if len(traces) > 1 else np.full(grid.size, np.nan)
    return grid, stack.mean(axis=0), std


def _groups(traces: list[PowerTrace]) -> list[tuple[tuple[str, str], list[PowerTrace]]]:
    keys = sorted({(t.controller, t.source) for t in traces}, key=lambda k: (k[0], k[1] != "hardware", k[1]))
    return [(k, [t for t in traces if (t.controller, t.source) == k]) for k in keys]


def power_figure(found: PowerTraces | list[PowerTrace], colours: dict[str, str], labels: dict | None = None) -> Figure:
    """Mean total motor power against time per controller and source, band = ±1 sample std.

    The walk (commanded 1 m/s) is shaded; before and after it the robot stands. A group
    of one trial is drawn as its trace, labelled n = 1, with no band.
    """
    import matplotlib.pyplot as plt

    from sawbench.report.render.figures import legend_width_in

    traces = found.traces if isinstance(found, PowerTraces) else list(found)
    groups = _groups(traces)
    room = legend_width_in([f"{(labels or {}).get(k, f'{k[0]} ({k[1]})')}, n = {len(g)}" for k, g in groups])
    width = 7.0 + room
    right = 1 - room / width
    fig, ax = plt.subplots(figsize=(width, 3.4))
    fig.subplots_adjust(left=0.08, right=right, bottom=0.16, top=0.9)
    if not traces:
        ax.text(0.5, 0.5, "no traces", transform=ax.transAxes, ha="center", va="center", gid="no-data")
        return fig
    walk_end = float(np.median([t.walk_s[1] for t in traces]))
    ax.axvspan(0.0, walk_end, color="#eeeeee", zorder=0, gid="walk")
    for (ctrl, src), group in groups:
        grid, mean, std = mean_band(group)
        colour = colours.get(ctrl, "black")
        name = (labels or {}).get((ctrl, src), f"{ctrl} ({src})")
        ax.plot(grid, mean, color=colour, linestyle="-" if src == "hardware" else "--",
                label=f"{name}, n = {len(group)}", gid=f"power:{ctrl}:{src}")
        if len(group) > 1:
            ax.fill_between(grid, mean - std, mean + std, color=colour, alpha=0.25, linewidth=0,
                            gid=f"band:{ctrl}:{src}")
    ax.set_xlabel("time from walk start (s)")
    ax.set_ylabel("total motor power (W)")
    ax.set_title("power over the walk (shaded: walking; before and after: standing)")
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    handles, names = ax.get_legend_handles_labels()
    fig.legend(handles, names, loc="center left", bbox_to_anchor=(right + 0.01, 0.5), fontsize=8, frameon=False)
    return fig


def caption(found: PowerTraces) -> str:
    """The figure caption: what is drawn and from how many trials."""
    n = len(found.traces)
    kinds = sorted({"motor logs" if t.source == "hardware" else "simulation traces" for t in found.traces})
    return (f"Total motor power against time, mean over trials with a ±1 sample-std band, from {n} walk"
            f"{'s' if n != 1 else ''} ({' and '.join(kinds)}; paper: power over a commanded 1 m/s run of 10 s, "
            "starting and ending standing)")


def note(records: pd.DataFrame, found: PowerTraces | None) -> str:
    """One sentence on where the power traces came from, or honestly why there are none."""
    walks = _energy_walks(records)
    n_sim = int(walks["source"].astype(str).eq("sim").sum()) if len(walks) else 0
    n_traces = len(found.traces) if found else 0
    parts = []
    if not len(walks):
        return "No power traces: no walk measured energy."
    if n_traces == 0:
        parts.append("No power traces.")
    else:
        parts.append(f"Power traces of {n_traces} of {len(walks)} walks that measured energy.")
    n_hw = len(walks) - n_sim
    missing_hw = n_hw - (sum(t.source == "hardware" for t in found.traces) if found else 0)
    if missing_hw > 0:
        parts.append(f"{missing_hw} hardware walk{'s have' if missing_hw != 1 else ' has'} no readable motor "
                     "log in the campaign folder.")
    missing_sim = n_sim - (sum(t.source == "sim" for t in found.traces) if found else 0)
    if missing_sim > 0:
        parts.append(f"{missing_sim} simulated walk{'s have' if missing_sim != 1 else ' has'} no trace in the "
                     "campaign folder (simulated with --no-traces).")
    if found and found.unreadable:
        parts.append("Unreadable: " + "; ".join(found.unreadable[:3])
                     + (f" and {len(found.unreadable) - 3} more." if len(found.unreadable) > 3 else "."))
    return " ".join(parts)
