"""The search path figure: the pushes an adaptive search chose, step by step.

One figure per controller (and source) whose push trials were placed by an adaptive search
(:mod:`sawbench.sim.search_chain`): one panel per direction, the force tried against the
search step, one line per push duration (a colour each), a filled marker where the robot
stood and a cross where it fell, and the search's final F50 (its posterior J50 divided by
the duration, from the ``impulse_tolerance`` table) as a dotted line in the duration's colour.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from sawbench.report.render import figure_jobs
from sawbench.report.render import figures
from sawbench.report.metrics.frame import prepare
from sawbench.report.metrics.search_tolerance import SEARCH_METHOD, learned_from
from sawbench.trials.trial import TestName

#: Colours of the durations (distinct from one another; the controller is named in the title).
DURATION_COLOURS = ["#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#000000"]


def search_paths(records: pd.DataFrame) -> pd.DataFrame:
    """The run search trials: controller, source, direction, duration_ms, step, force_n, fell
    (sorted by campaign and step within each direction and duration)."""
    cols = ["controller", "source", "direction", "duration_ms", "search_step", "force_n", "fell"]
    if records.empty or "search_step" not in records or not records["search_step"].notna().any():
        return pd.DataFrame(columns=cols)
    df = prepare(records, TestName.PUSH)
    run = df[learned_from(df)]
    run = run.sort_values(["controller", "source", "direction", "duration_ms", "campaign_id", "search_step"],
                          kind="stable")
    out = run[cols].copy()
    out["fell"] = out["fell"].astype(bool)
    out["step"] = out.groupby(["controller", "source", "direction", "duration_ms"]).cumcount() + 1
    return out.drop(columns="search_step").reset_index(drop=True)


def final_f50(tolerance: pd.DataFrame) -> dict[tuple, float]:
    """(controller, source, direction, duration_ms) -> the search's final F50 (N)."""
    if tolerance.empty or "method" not in tolerance:
        return {}
    rows = tolerance[(tolerance["method"] == SEARCH_METHOD) & tolerance["impulse_ns_50"].notna()]
    return {(r.controller, r.source, r.direction, float(r.duration_ms)): float(r.impulse_ns_50) / (r.duration_ms / 1000.0)
            for r in rows.itertuples(index=False)}


def search_path_figure(paths: pd.DataFrame, f50: dict[tuple, float], controller: str, source: str,
                       label: str | None = None) -> Figure:
    """The search path of one controller and source (see the module docstring)."""
    mine = paths[(paths["controller"] == controller) & (paths["source"] == source)]
    dirs = figures._directions(mine["direction"]) or ["+x"]
    durations = sorted(mine["duration_ms"].unique())
    colour = {d: DURATION_COLOURS[i % len(DURATION_COLOURS)] for i, d in enumerate(durations)}
    width = min(figures.A4_PRINT_WIDTH_IN * 1.4, 2.6 * len(dirs) + 1.9)
    fig = Figure(figsize=(width, 3.0))
    axes = fig.subplots(1, len(dirs), squeeze=False, sharey=True)[0]
    fig.subplots_adjust(left=0.75 / width, right=1 - 1.3 / width, bottom=0.17, top=0.84, wspace=0.1)
    for ax, d in zip(axes, dirs):
        sub = mine[mine["direction"] == d]
        for dur in durations:
            g = sub[sub["duration_ms"] == dur]
            if g.empty:
                continue
            c = colour[dur]
            ax.plot(g["step"], g["force_n"], color=c, linewidth=1.0, gid=f"path:{d}:{dur:g}",
                    label=f"{dur:g} ms")
            stood, fell = g[~g["fell"]], g[g["fell"]]
            ax.scatter(stood["step"], stood["force_n"], color=c, marker="o", s=22, zorder=3,
                       gid=f"stood:{d}:{dur:g}")
            ax.scatter(fell["step"], fell["force_n"], color=c, marker="x", s=30, zorder=3,
                       gid=f"fell:{d}:{dur:g}")
            final = f50.get((controller, source, d, float(dur)))
            if final is not None and np.isfinite(final):
                ax.axhline(final, color=c, linestyle=":", linewidth=1.0, gid=f"f50:{d}:{dur:g}")
        ax.set_title(f"push {d}")
        ax.set_xlabel("search step")
        if not sub.empty:
            ax.set_xticks(range(1, int(sub["step"].max()) + 1))
    axes[0].set_ylabel("force tried (N)")
    handles, names = figures.legend_entries(axes)
    from matplotlib.lines import Line2D
    handles += [Line2D([], [], color="0.3", marker="o", linestyle="none"),
                Line2D([], [], color="0.3", marker="x", linestyle="none"),
                Line2D([], [], color="0.3", linestyle=":")]
    names += ["stood", "fell", "final F50"]
    fig.legend(handles, names, loc="center right", frameon=False, fontsize=8)
    fig.suptitle(f"Adaptive search path, {label or f'{controller} ({source})'}", fontsize=10)
    return fig


def search_jobs(records: pd.DataFrame | None, tolerance: pd.DataFrame, labels: dict | None = None
                ) -> list[figure_jobs.FigureJob]:
    """One drawing job per controller and source with search trials (report section ``tolerance``)."""
    if records is None:
        return []
    paths = search_paths(records)
    if paths.empty:
        return []
    f50 = final_f50(tolerance)
    jobs = []
    for ctrl, src in figures._series(paths):
        label = figures._label(labels, ctrl, src)
        mine = paths[(paths["controller"] == ctrl) & (paths["source"] == src)]
        finals = sorted((k, v) for k, v in f50.items() if k[0] == ctrl and k[1] == src)
        jobs.append(figure_jobs.FigureJob(
            "tolerance", figures.safe_name("push-search", ctrl, src),
            lambda ctrl=ctrl, src=src, label=label: (search_path_figure(paths, f50, ctrl, src, label), {}),
            (mine, finals, label), cost=1.5,
            info={"caption": f"Adaptive search path, {label}: the force of each push against the search step, "
                             "per direction and duration (dot: stood, cross: fell; dotted: the search's final F50)"}))
    return jobs
