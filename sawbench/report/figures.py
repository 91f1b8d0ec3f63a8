"""The report's figures, after the paper: push success grids (Fig. 3), success against
impulse with the fitted curve, rotation drift and angular error (Fig. 4), and distance,
velocity and energy (Fig. 5).

Each ``*_figure`` function takes metric tables and returns a matplotlib Figure (Agg
backend, never a window). One colour per controller throughout, from the Okabe-Ito
colour-blind-safe palette; simulation is drawn hatched / hollow / dashed next to
hardware in the same colour.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from sawbench.report.tolerance import fitted_curve

OKABE_ITO = ["#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442", "#000000"]
SUCCESS_CMAP = "cividis"  # perceptually uniform and readable with colour-vision deficiency
UNTESTED_COLOUR = "#d9d9d9"
UNTESTED_HATCH = "///"
SIM_HATCH = "//"
DIRECTION_ORDER = ["+x", "-x", "+y", "-y"]


def controller_colours(controllers) -> dict[str, str]:
    """A stable colour per controller (sorted names, palette order, cycling if needed)."""
    names = sorted({str(c) for c in controllers})
    return {c: OKABE_ITO[i % len(OKABE_ITO)] for i, c in enumerate(names)}


def _directions(values) -> list[str]:
    present = list(dict.fromkeys(values))
    return [d for d in DIRECTION_ORDER if d in present] + sorted(d for d in present if d not in DIRECTION_ORDER)


def _series(table: pd.DataFrame) -> list[tuple[str, str]]:
    """(controller, source) pairs in a fixed order: controllers sorted, hardware first."""
    pairs = table[["controller", "source"]].drop_duplicates().itertuples(index=False)
    return sorted(pairs, key=lambda p: (p[0], p[1] != "hardware", p[1]))


def push_grid_figure(push: pd.DataFrame, controller: str, source: str, colours: dict[str, str]) -> Figure:
    """Success-rate grid per direction (rows: force, columns: duration) for one controller.

    Every cell with run trials is coloured by success rate and annotated
    successes/trials (plus the count not run because of the stop rule); a condition
    with no run trial is grey and hatched with "not tested", so it never reads as 0 %.
    The axes are the union of conditions over all controllers, so grids line up.
    """
    dirs = _directions(push["direction"])
    width = 3.2 * len(dirs) + 0.9
    fig, axes = plt.subplots(1, len(dirs), figsize=(width, 3.4), squeeze=False)
    # Fixed margins: constrained layout would triple the drawing time of a report.
    fig.subplots_adjust(left=0.7 / width, right=1 - 0.9 / width, bottom=0.16, top=0.82, wspace=0.35)
    mine = push[(push["controller"] == controller) & (push["source"] == source)]
    image = None
    for ax, d in zip(axes[0], dirs):
        all_d = push[push["direction"] == d]
        forces = sorted(all_d["force_n"].unique())
        durations = sorted(all_d["duration_ms"].unique())
        grid = np.full((len(forces), len(durations)), np.nan)
        sub = mine[mine["direction"] == d].set_index(["force_n", "duration_ms"])
        for i, f in enumerate(forces):
            for j, t in enumerate(durations):
                row = sub.loc[(f, t)] if (f, t) in sub.index else None
                if row is not None and row["trials"] > 0:
                    grid[i, j] = row["success_rate"]
                    label = f"{int(row['successes'])}/{int(row['trials'])}"
                    if row["not_run"] > 0:
                        label += f"\n+{int(row['not_run'])} not run"
                    shade = plt.get_cmap(SUCCESS_CMAP)(row["success_rate"])
                    ink = "black" if (0.299 * shade[0] + 0.587 * shade[1] + 0.114 * shade[2]) > 0.5 else "white"
                    ax.text(j, i, label, ha="center", va="center", fontsize=7, color=ink, gid="cell-label")
                else:
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor=UNTESTED_COLOUR,
                                           hatch=UNTESTED_HATCH, edgecolor="#9a9a9a", linewidth=0, gid="untested"))
                    text = "not tested"
                    if row is not None and row["not_run"] > 0:
                        text = f"0/0\n{int(row['not_run'])} not run"
                    ax.text(j, i, text, ha="center", va="center", fontsize=7, color="#333333", gid="cell-label")
        image = ax.imshow(np.ma.masked_invalid(grid), cmap=SUCCESS_CMAP, vmin=0, vmax=1, origin="lower",
                          aspect="auto")
        ax.set_xticks(range(len(durations)), [f"{t:g}" for t in durations])
        ax.set_yticks(range(len(forces)), [f"{f:g}" for f in forces])
        ax.set_xlabel("duration (ms)")
        ax.set_ylabel("force (N)")
        ax.set_title(f"push {d}")
    if image is not None:
        cax = fig.add_axes((1 - 0.7 / width, 0.16, 0.15 / width, 0.66))
        fig.colorbar(image, cax=cax, label="success rate")
    fig.suptitle(f"{controller} ({source})", color=colours.get(controller, "black"), fontweight="bold")
    return fig


def success_impulse_figure(push: pd.DataFrame, tolerance: pd.DataFrame, colours: dict[str, str]) -> Figure:
    """Success rate per condition against impulse, with the pooled logistic fit per controller.

    Markers: filled for hardware, hollow for simulation, area growing with the trials run. The
    fitted curve is drawn only over the tested impulse range and only where the fit is ok.
    """
    dirs = _directions(push["direction"])
    fig, axes = plt.subplots(1, len(dirs), figsize=(3.4 * len(dirs), 3.6), squeeze=False, sharey=True)
    fig.subplots_adjust(left=0.8 / (3.4 * len(dirs)), right=0.98, bottom=0.3, top=0.9, wspace=0.12)
    run = push[push["trials"] > 0]
    biggest = max(1, int(run["trials"].max())) if not run.empty else 1
    for ax, d in zip(axes[0], dirs):
        for ctrl, src in _series(run):
            sub = run[(run["direction"] == d) & (run["controller"] == ctrl) & (run["source"] == src)]
            if sub.empty:
                continue
            colour = colours[ctrl]
            hollow = src != "hardware"
            ax.scatter(sub["impulse_ns"], sub["success_rate"], s=10 + 50 * sub["trials"] / biggest,
                       facecolors="none" if hollow else colour, edgecolors=colour, label=f"{ctrl} ({src})",
                       gid=f"points:{ctrl}:{src}")
            fit = tolerance[(tolerance["controller"] == ctrl) & (tolerance["source"] == src)
                            & (tolerance["direction"] == d) & tolerance["duration_ms"].isna()]
            if not fit.empty:
                xs, ys = fitted_curve(fit.iloc[0].to_dict())
                if xs.size:
                    ax.plot(xs, ys, color=colour, linestyle="--" if hollow else "-", gid=f"fit:{ctrl}:{src}")
        ax.set_title(f"push {d}")
        ax.set_xlabel("impulse (N·s)")
        ax.set_ylim(-0.05, 1.05)
    axes[0][0].set_ylabel("success rate")
    handles, labels = axes[0][0].get_legend_handles_labels()
    for ax in axes[0][1:]:
        h, lab = ax.get_legend_handles_labels()
        for hh, ll in zip(h, lab):
            if ll not in labels:
                handles.append(hh)
                labels.append(ll)
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), fontsize=8, frameon=False)
    return fig


def _grouped_bars(ax, table: pd.DataFrame, category_col: str, mean_col: str, std_col: str,
                  colours: dict[str, str], category_fmt=str) -> None:
    """Bars of ``mean_col`` with ``std_col`` error bars: one group per category, one bar per series."""
    cats = sorted(table[category_col].dropna().unique())
    series = _series(table)
    width = 0.8 / max(1, len(series))
    for k, (ctrl, src) in enumerate(series):
        sub = table[(table["controller"] == ctrl) & (table["source"] == src)].set_index(category_col)
        xs, means, stds = [], [], []
        for i, c in enumerate(cats):
            if c in sub.index and not pd.isna(sub.loc[c, mean_col]):
                xs.append(i - 0.4 + width * (k + 0.5))
                means.append(float(sub.loc[c, mean_col]))
                s = sub.loc[c, std_col]
                stds.append(0.0 if pd.isna(s) else float(s))
        if not xs:
            continue
        ax.bar(xs, means, width=width * 0.95, yerr=stds, capsize=3, color=colours[ctrl],
               hatch=SIM_HATCH if src != "hardware" else None, edgecolor="white" if src != "hardware" else None,
               label=f"{ctrl} ({src})", gid=f"bars:{ctrl}:{src}")
    ax.set_xticks(range(len(cats)), [category_fmt(c) for c in cats])


def rotation_figure(rotation: pd.DataFrame, colours: dict[str, str]) -> Figure:
    """Fig. 4: lateral drift and |angular error|, mean with sample-std error bars, per duration."""
    fig, (ax_d, ax_a) = plt.subplots(1, 2, figsize=(9, 3.8))
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.3, top=0.9, wspace=0.25)
    table = rotation[rotation["trials"] > 0]
    _grouped_bars(ax_d, table, "duration_s", "drift_m_mean", "drift_m_std", colours, lambda c: f"{c:g} s")
    _grouped_bars(ax_a, table, "duration_s", "angle_error_deg_mean_abs", "angle_error_deg_std", colours,
                  lambda c: f"{c:g} s")
    ax_d.set_ylabel("drift (m)")
    ax_d.set_title("lateral drift")
    ax_a.set_ylabel("|angular error| (deg)")
    ax_a.set_title("angular error")
    for ax in (ax_d, ax_a):
        ax.set_xlabel("rotation duration")
        ax.set_ylim(bottom=0)
    _legend_below(fig, ax_d)
    return fig


def walk_figure(velocity: pd.DataFrame, energy: pd.DataFrame, colours: dict[str, str]) -> Figure:
    """Fig. 5: distance walked (commanded distance dotted), mean velocity and energy per metre."""
    fig, (ax_dist, ax_vel, ax_en) = plt.subplots(1, 3, figsize=(12, 3.8))
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.3, top=0.9, wspace=0.3)
    vel = velocity[velocity["trials"] > 0].copy()
    if "velocity_m_s_std" not in vel:
        vel["velocity_m_s_std"] = np.nan

    def fmt(c):
        return f"{c:g} m/s"

    _grouped_bars(ax_dist, vel, "commanded_m_s", "distance_m_mean", "distance_m_std", colours, fmt)
    _grouped_bars(ax_vel, vel, "commanded_m_s", "velocity_m_s_mean", "velocity_m_s_std", colours, fmt)
    cats = sorted(vel["commanded_m_s"].dropna().unique())
    for i, c in enumerate(cats):
        dist = vel.loc[vel["commanded_m_s"] == c, "commanded_distance_m"].max()
        ax_dist.hlines(dist, i - 0.45, i + 0.45, colors="black", linestyles=":", gid="commanded")
        ax_vel.hlines(c, i - 0.45, i + 0.45, colors="black", linestyles=":", gid="commanded")
    if not energy.empty:
        _grouped_bars(ax_en, energy, "commanded_m_s", "energy_j_per_m_mean", "energy_j_per_m_std", colours, fmt)
    ax_dist.set_ylabel("distance (m)")
    ax_dist.set_title("distance walked (dotted: commanded)")
    ax_vel.set_ylabel("mean velocity (m/s)")
    ax_vel.set_title("velocity")
    ax_en.set_ylabel("positive work per metre (J/m)")
    ax_en.set_title("energy")
    for ax in (ax_dist, ax_vel, ax_en):
        ax.set_xlabel("commanded velocity")
    _legend_below(fig, ax_dist if vel.shape[0] else ax_en)
    return fig


def _legend_below(fig: Figure, ax) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), fontsize=8, frameon=False)


def save_figure(fig: Figure, directory: Path, name: str, formats=("png", "svg"), dpi: int = 110) -> dict[str, Path]:
    """Write ``fig`` as ``directory/name.<fmt>`` for each format and close it."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = {}
    for fmt in formats:
        path = directory / f"{name}.{fmt}"
        fig.savefig(path, dpi=dpi, format=fmt, metadata={"Date": None} if fmt == "svg" else None)
        paths[fmt] = path
    plt.close(fig)
    return paths


def safe_name(*parts: str) -> str:
    """A file-name-safe slug of ``parts`` (for per-controller figure files)."""
    raw = "-".join(str(p) for p in parts)
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in raw)


__all__ = [
    "OKABE_ITO",
    "controller_colours",
    "push_grid_figure",
    "rotation_figure",
    "safe_name",
    "save_figure",
    "success_impulse_figure",
    "walk_figure",
]
