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
from PIL import Image
from PIL.PngImagePlugin import PngInfo

from sawbench.report.render.text_cache import TextCachingCanvas
from sawbench.report.metrics.tolerance import fitted_curve

OKABE_ITO = ["#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442", "#000000"]
#: Success-rate colour scale: perceptually uniform, readable with colour-vision deficiency, and
#: with no grey anywhere (chroma >= 0.27), so a partial success never looks like an empty cell.
SUCCESS_CMAP = "viridis"
NOT_RUN_HATCH = "///"  # hatching alone means: planned, not run (the stop rule skipped it)
SIM_HATCH = "//"
DIRECTION_ORDER = ["+x", "-x", "+y", "-y"]
#: Printable width of an A4 page with the report's 12 mm margins, in inches. Figures meant to be
#: read on paper are drawn at this width (or less) and printed at their own size (see html.py).
A4_PRINT_WIDTH_IN = (210 - 2 * 12) / 25.4
#: Font size of the push-grid cell labels; printed at the figure's own size, at least 7 pt.
CELL_FONT_PT = 7.5
DPI = 110


def controller_colours(controllers) -> dict[str, str]:
    """A stable colour per controller (sorted names, palette order, cycling if needed)."""
    names = sorted({str(c) for c in controllers})
    return {c: OKABE_ITO[i % len(OKABE_ITO)] for i, c in enumerate(names)}


def series_labels(records: pd.DataFrame) -> dict[tuple[str, str], str]:
    """Legend label per (controller, source): "name (source)", plus the robot when robots differ.

    When the records hold more than one robot (a Digit campaign next to a T1 one), each
    label names the robot(s) its controller ran on: "clock (sim, digit)".
    """
    if records.empty:
        return {}
    robots = records["robot"].astype(object).where(records["robot"].notna(), None) if "robot" in records \
        else pd.Series([None] * len(records), index=records.index)
    many = robots.dropna().nunique() > 1
    src = records["source"].astype(object).where(records["source"].notna(), "unrecorded")
    out = {}
    frame = pd.DataFrame({"c": records["controller"].astype(str), "s": src.astype(str), "r": robots})
    for (c, s_), g in frame.groupby(["c", "s"], sort=True):
        names = sorted(str(r) for r in g["r"].dropna().unique())
        out[(c, s_)] = f"{c} ({s_}, {'/'.join(names)})" if many and names else f"{c} ({s_})"
    return out


def _label(labels: dict | None, ctrl: str, src: str) -> str:
    return (labels or {}).get((ctrl, src), f"{ctrl} ({src})")


def _directions(values) -> list[str]:
    present = list(dict.fromkeys(values))
    return [d for d in DIRECTION_ORDER if d in present] + sorted(d for d in present if d not in DIRECTION_ORDER)


def _series(table: pd.DataFrame) -> list[tuple[str, str]]:
    """(controller, source) pairs in a fixed order: controllers sorted, hardware first."""
    pairs = table[["controller", "source"]].drop_duplicates().itertuples(index=False)
    return sorted(pairs, key=lambda p: (p[0], p[1] != "hardware", p[1]))


def legend_entries(axes) -> tuple[list, list[str]]:
    """The (handles, labels) of ``axes`` for one figure legend: each label once, first seen first."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    return handles, labels


def _legend_beside(fig: Figure, axes, right: float) -> None:
    """One legend for the figure, right of the axes (never over data); ``right``: axes' right edge."""
    handles, labels = legend_entries(axes)
    if handles:
        fig.legend(handles, labels, loc="center left", bbox_to_anchor=(right + 0.01, 0.5), fontsize=8,
                   frameon=False, borderaxespad=0.0)


def legend_width_in(labels) -> float:
    """Room (inches) for a legend of ``labels`` at 8 pt beside the axes: marker plus the longest label.

    DejaVu Sans at 8 pt averages under 0.07 in per character; the estimate keeps the legend
    inside the figure without a second layout pass (constrained or tight layout would
    redraw every figure).
    """
    longest = max((len(str(lab)) for lab in labels), default=0)
    return max(1.0, 0.45 + 0.07 * longest)


def _series_names(table: pd.DataFrame, labels: dict | None) -> list[str]:
    return [_label(labels, c, s) for c, s in _series(table)] if len(table) else []


def _no_data(ax, what: str = "no data") -> None:
    ax.text(0.5, 0.5, what, transform=ax.transAxes, ha="center", va="center", color="#555555", gid="no-data")
    ax.set_xticks([])
    ax.set_yticks([])


def success_impulse_figure(push: pd.DataFrame, tolerance: pd.DataFrame, colours: dict[str, str],
                           labels: dict | None = None) -> Figure:
    """Success rate per condition against impulse, with the pooled logistic fit per controller.

    One panel per direction with run trials (a direction nothing was run in has no panel).
    Markers: filled for hardware, hollow for simulation, area growing with the trials run. The
    fitted curve is drawn only over the tested impulse range and only where the fit is ok.
    The legend sits right of the panels.
    """
    run = push[push["trials"] > 0]
    dirs = _directions(run["direction"]) or ["+x"]
    room = legend_width_in(_series_names(run, labels))
    width = 2.9 * len(dirs) + 0.8 + room
    right = 1 - room / width
    fig, axes = plt.subplots(1, len(dirs), figsize=(width, 3.2), squeeze=False, sharey=True)
    fig.subplots_adjust(left=0.7 / width, right=right, bottom=0.17, top=0.88, wspace=0.12)
    biggest = max(1, int(run["trials"].max())) if not run.empty else 1
    # each series' rows and pooled fit per direction, split once (a pair of masks per panel and series was
    # most of this figure's building)
    keys = ["direction", "controller", "source"]
    parts = {k: g for k, g in run.groupby(keys, sort=False)} if not run.empty else {}
    pooled = tolerance[tolerance["duration_ms"].isna()] if "duration_ms" in tolerance else tolerance.iloc[:0]
    fits = {k: g.iloc[0].to_dict() for k, g in pooled.groupby(keys, sort=False)} if not pooled.empty else {}
    for ax, d in zip(axes[0], dirs):
        if run.empty:
            _no_data(ax)
            continue
        for ctrl, src in _series(run):
            sub = parts.get((d, ctrl, src))
            if sub is None:
                continue
            colour = colours[ctrl]
            hollow = src != "hardware"
            ax.scatter(sub["impulse_ns"], sub["success_rate"], s=10 + 50 * sub["trials"] / biggest,
                       facecolors="none" if hollow else colour, edgecolors=colour, label=_label(labels, ctrl, src),
                       gid=f"points:{ctrl}:{src}")
            fit = fits.get((d, ctrl, src))
            if fit is not None:
                xs, ys = fitted_curve(fit)
                if xs.size:
                    ax.plot(xs, ys, color=colour, linestyle="--" if hollow else "-", gid=f"fit:{ctrl}:{src}")
        ax.set_title(f"push {d}")
        ax.set_xlabel("impulse (N·s)")
        ax.set_ylim(-0.05, 1.05)
    axes[0][0].set_ylabel("success rate")
    _legend_beside(fig, axes[0], right)
    return fig


def _grouped_bars(ax, table: pd.DataFrame, category_col: str, mean_col: str, std_col: str,
                  colours: dict[str, str], category_fmt=str, labels: dict | None = None) -> bool:
    """Bars of ``mean_col`` with ``std_col`` error bars: one group per category, one bar per series.

    A bar of one trial has no error bar (a spread of one value is undefined) and is marked
    "n = 1" instead. Returns whether anything was drawn; an empty panel says "no data".
    """
    table = table[table[mean_col].notna()] if mean_col in table else table.iloc[0:0]
    cats = sorted(table[category_col].dropna().unique())
    if not cats:
        _no_data(ax)
        return False
    series = _series(table)
    width = 0.8 / max(1, len(series))
    spread = table[std_col].fillna(0.0) if std_col in table else 0.0
    top = float((table[mean_col] + spread).max())
    positive = bool((table[mean_col] >= 0).all())
    for k, (ctrl, src) in enumerate(series):
        sub = table[(table["controller"] == ctrl) & (table["source"] == src)].set_index(category_col)
        xs, means, stds, ones = [], [], [], []
        for i, c in enumerate(cats):
            if c in sub.index and not pd.isna(sub.loc[c, mean_col]):
                x = i - 0.4 + width * (k + 0.5)
                xs.append(x)
                means.append(float(sub.loc[c, mean_col]))
                s = sub.loc[c, std_col] if std_col in sub else np.nan
                n = int(sub.loc[c, "trials"]) if "trials" in sub else 2
                stds.append(0.0 if pd.isna(s) or n < 2 else float(s))
                if n == 1:
                    ones.append((x, means[-1]))
        if not xs:
            continue
        ax.bar(xs, means, width=width * 0.95, color=colours[ctrl],
               hatch=SIM_HATCH if src != "hardware" else None, edgecolor="white" if src != "hardware" else None,
               label=_label(labels, ctrl, src), gid=f"bars:{ctrl}:{src}")
        spread = [(x, m, e) for x, m, e in zip(xs, means, stds) if e > 0]
        if spread:  # error bars only where a spread exists (two trials or more)
            ex, em, ee = zip(*spread)
            ax.errorbar(ex, em, yerr=ee, fmt="none", ecolor="#222222", elinewidth=1, capsize=3,
                        gid=f"std:{ctrl}:{src}")
        for x, m in ones:
            ax.annotate("n = 1", (x, max(m, 0.0)), xytext=(0, 2), textcoords="offset points", ha="center",
                        va="bottom", fontsize=7, rotation=90 if len(series) > 3 else 0, gid="n=1")
    ax.set_xticks(range(len(cats)), [category_fmt(c) for c in cats])
    if positive and top > 0:  # headroom for the "n = 1" marks
        ax.set_ylim(0, top * 1.18)
    return True


def rotation_figure(rotation: pd.DataFrame, colours: dict[str, str], labels: dict | None = None) -> Figure:
    """Fig. 4: lateral drift and |angular error|, mean with sample-std error bars, per duration."""
    room = legend_width_in(_series_names(rotation[rotation["trials"] > 0], labels))
    width = 7.4 + room
    right = 1 - room / width
    fig, (ax_d, ax_a) = plt.subplots(1, 2, figsize=(width, 3.4))
    fig.subplots_adjust(left=0.08, right=right, bottom=0.17, top=0.88, wspace=0.3)
    table = rotation[rotation["trials"] > 0]
    _grouped_bars(ax_d, table, "duration_s", "drift_m_mean", "drift_m_std", colours, lambda c: f"{c:g} s", labels)
    _grouped_bars(ax_a, table, "duration_s", "angle_error_deg_mean_abs", "angle_error_deg_std", colours,
                  lambda c: f"{c:g} s", labels)
    ax_d.set_ylabel("drift (m)")
    ax_d.set_title("lateral drift")
    ax_a.set_ylabel("|angular error| (deg)")
    ax_a.set_title("angular error")
    for ax in (ax_d, ax_a):
        ax.set_xlabel("rotation duration")
    _legend_beside(fig, (ax_d, ax_a), right)
    return fig


def walk_figure(velocity: pd.DataFrame, energy: pd.DataFrame, colours: dict[str, str],
                labels: dict | None = None) -> Figure:
    """Fig. 5: distance walked (commanded distance dotted), mean velocity and energy per metre.

    The distance and velocity panels are drawn when walks were measured, the energy panel
    when positive work was; a figure never holds an empty panel.
    """
    vel = velocity[velocity["trials"] > 0].copy() if not velocity.empty else velocity.copy()
    en = energy[energy["trials"] > 0] if not energy.empty else energy
    panels = (["distance", "velocity"] if not vel.empty else []) + (["energy"] if not en.empty else [])
    panels = panels or ["velocity"]
    room = legend_width_in(_series_names(pd.concat([t[["controller", "source"]] for t in (vel, en) if len(t)])
                                         if len(vel) or len(en) else vel, labels))
    width = 3.3 * len(panels) + 0.8 + room
    right = 1 - room / width
    fig, axes = plt.subplots(1, len(panels), figsize=(width, 3.4), squeeze=False)
    fig.subplots_adjust(left=0.65 / width, right=right, bottom=0.17, top=0.88, wspace=0.4)
    ax_of = dict(zip(panels, axes[0]))

    def fmt(c):
        return f"{c:g} m/s"

    if "distance" in ax_of:
        ax_dist, ax_vel = ax_of["distance"], ax_of["velocity"]
        _grouped_bars(ax_dist, vel, "commanded_m_s", "distance_m_mean", "distance_m_std", colours, fmt, labels)
        _grouped_bars(ax_vel, vel, "commanded_m_s", "velocity_m_s_mean", "velocity_m_s_std", colours, fmt, labels)
        cats = sorted(vel["commanded_m_s"].dropna().unique())
        for i, c in enumerate(cats):
            dist = vel.loc[vel["commanded_m_s"] == c, "commanded_distance_m"].max()
            ax_dist.hlines(dist, i - 0.45, i + 0.45, colors="black", linestyles=":", gid="commanded")
            ax_vel.hlines(c, i - 0.45, i + 0.45, colors="black", linestyles=":", gid="commanded")
        ax_dist.set_ylim(0, max(ax_dist.get_ylim()[1], float(np.nanmax(vel["commanded_distance_m"])) * 1.12))
        ax_vel.set_ylim(0, max(ax_vel.get_ylim()[1], max(cats) * 1.12))
        ax_dist.set_ylabel("distance (m)")
        ax_dist.set_title("distance walked (dotted: commanded)")
        ax_vel.set_ylabel("mean velocity (m/s)")
        ax_vel.set_title("velocity")
    elif "velocity" in ax_of:
        _no_data(ax_of["velocity"])
    if "energy" in ax_of:
        _grouped_bars(ax_of["energy"], en, "commanded_m_s", "energy_j_per_m_mean", "energy_j_per_m_std", colours,
                      fmt, labels)
        ax_of["energy"].set_ylabel("positive work per metre (J/m)")
        ax_of["energy"].set_title("energy")
    for ax in axes[0]:
        ax.set_xlabel("commanded velocity")
    _legend_beside(fig, axes[0], right)
    return fig


#: zlib level of the PNG files: 1 writes in half the time of the default 6, and the files
#: (RGB: the figures are opaque) are no larger than matplotlib's RGBA at level 6.
PNG_COMPRESS_LEVEL = 1


def write_png(fig: Figure, path: Path, dpi: int = DPI) -> None:
    """Draw ``fig`` at ``dpi`` and write it as a PNG.

    Drawn by :class:`sawbench.report.render.text_cache.TextCachingCanvas` (each distinct label
    rasterised once per process) and written by Pillow as RGB when the figure is opaque
    (RGBA otherwise) at :data:`PNG_COMPRESS_LEVEL`.
    """
    canvas = fig.canvas if isinstance(fig.canvas, TextCachingCanvas) else TextCachingCanvas(fig)
    saved_dpi = fig.dpi
    try:
        fig.dpi = dpi
        draw = getattr(fig, "sawbench_draw_png", None)  # a figure that draws itself in layers (PushGrids)
        if draw is not None:
            draw(canvas)
        else:
            canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        pixels = rgba[..., :3] if rgba[..., 3].min() == 255 else rgba
        info = PngInfo()
        info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")
        Image.fromarray(np.ascontiguousarray(pixels)).save(path, format="png", pnginfo=info, dpi=(dpi, dpi),
                                                           compress_level=PNG_COMPRESS_LEVEL)
    finally:
        fig.dpi = saved_dpi


def save_figure(fig: Figure, directory: Path, name: str, formats=("png",), dpi: int = DPI,
                close: bool = True) -> dict[str, Path]:
    """Write ``fig`` as ``directory/name.<fmt>`` for each format and close it (unless not ``close``).

    PNG: see :func:`write_png`. SVG keeps its text as text (smaller, searchable, and about
    a third faster to write than text as outlines).
    """
    directory.mkdir(parents=True, exist_ok=True)
    paths = {}
    for fmt in formats:
        path = directory / f"{name}.{fmt}"
        if fmt == "png":
            write_png(fig, path, dpi)
        else:
            with matplotlib.rc_context({"svg.fonttype": "none"}):
                fig.savefig(path, dpi=dpi, format=fmt, metadata={"Date": None} if fmt == "svg" else None)
        paths[fmt] = path
    if close:
        plt.close(fig)
    return paths


def safe_name(*parts: str) -> str:
    """A file-name-safe slug of ``parts`` (for per-controller figure files)."""
    raw = "-".join(str(p) for p in parts)
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in raw)


__all__ = [
    "OKABE_ITO",
    "controller_colours",
    "rotation_figure",
    "series_labels",
    "safe_name",
    "save_figure",
    "success_impulse_figure",
    "walk_figure",
]
