"""The trade-off figure: one small panel per metric of the verdict, the controllers side by side.

Each panel shows one metric of the metric registry (:mod:`sawbench.report.metrics.registry`:
impulse tolerance per direction, push success per direction, |angular error|, its median
and drift per rotation condition, |velocity error| per walk, energy per metre, cost of
transport) for every controller and source, in the registry's order, with its label and
its better direction, and a 95 % interval:

- impulse tolerance: J50 with its Fieller interval (``impulse_tolerance``, pooled over
  durations); where the table gives a bound instead the bound is drawn, never a point
  (``no_failures`` / ``above_tested_range``: an upward triangle at the largest impulse
  tested, J50 is more than that; ``no_successes`` / ``below_tested_range``: a downward
  triangle; ``separated``: a bar between the bracketing impulses);
- push success: successes / trials per direction, pooled over the conditions every
  controller and source that pushed in that direction ran there, Wilson interval;
- the continuous metrics: from the same per-trial values the verdict compares
  (:mod:`sawbench.report.metrics.values`): the mean with its t-interval, or for a median
  metric the median with the distribution-free interval of order statistics.

A single trial gets no interval: the point is labelled "n = 1". Every interval is clamped
to the metric's domain and never drawn past its own point (a Wilson bound of 1.4e-17 at
0/24 successes is 0). A metric without data has no panel. Colours are
:func:`sawbench.report.render.figures.controller_colours`; hardware is filled, simulation
hollow, as in the report's other figures.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from scipy import stats as _st

from sawbench.report.metrics import registry
from sawbench.report.metrics.push import pooled_push
from sawbench.report.render import figures, html
from sawbench.report.stats.core import wilson_interval
from sawbench.report.verdict.compare import mean_t_interval

BETTER_TEXT = {registry.Better.HIGHER: "better ↑", registry.Better.LOWER: "better ↓"}
#: Columns of :func:`panel_data` rows.
POINT_COLUMNS = ["metric", "group", "controller", "source", "kind", "value", "low", "high", "n", "target"]
PANEL_SIZE = (4.2, 2.8)  # inches: readable at phone width with one panel per row
#: Axes edges of a panel (fractions of PANEL_SIZE); the legend sits right of the axes when it fits.
PANEL_LEFT, PANEL_RIGHT, PANEL_BOTTOM, PANEL_TOP = 0.17, 0.64, 0.14, 0.76
LEGEND_ROW_IN = 0.19  # one legend entry at 8 pt, with its spacing


def legend_layout(names) -> tuple[str, int, float]:
    """Where a panel's legend of ``names`` goes: ("beside", 1, 0.0) when it fits right of the
    axes, else ("below", columns, height in inches added under the axes) so that no label is
    cut (a long controller name would run off the figure beside the axes)."""
    names = list(dict.fromkeys(names))
    room = figures.legend_width_in(names)
    beside = PANEL_SIZE[0] * (1 - PANEL_RIGHT)
    if room <= beside + 0.05 and len(names) * LEGEND_ROW_IN <= PANEL_SIZE[1] * 0.9:
        return "beside", 1, 0.0
    columns = max(1, min(len(names), int((PANEL_SIZE[0] - 0.2) // room)))
    return "below", columns, math.ceil(len(names) / columns) * LEGEND_ROW_IN + 0.1


def _point(metric, group, ctrl, src, kind, value, low=math.nan, high=math.nan, n=0, target=math.nan) -> dict:
    value, low, high = float(value), float(low), float(high)
    if kind == "estimate" and not math.isnan(value):
        # an interval never reaches past its own point (rounding in a bound: 1.4e-17 at 0/24)
        low = min(low, value) if not math.isnan(low) else low
        high = max(high, value) if not math.isnan(high) else high
    return {"metric": str(metric), "group": group, "controller": str(ctrl), "source": str(src), "kind": kind,
            "value": value, "low": low, "high": high, "n": int(n), "target": float(target)}


def _tolerance_points(tol: pd.DataFrame) -> list[dict]:
    out = []
    if tol.empty:
        return out
    m = registry.MetricId.PUSH_IMPULSE_TOLERANCE
    pooled = tol[tol["duration_ms"].isna()]
    for r in pooled.itertuples(index=False):
        if r.status == "ok" and not pd.isna(r.impulse_ns_50):
            out.append(_point(m, r.direction, r.controller, r.source, "estimate", r.impulse_ns_50, r.ci_low,
                              r.ci_high, r.trials))
        elif r.status in ("no_failures", "above_tested_range") and not pd.isna(r.bracket_low_ns):
            out.append(_point(m, r.direction, r.controller, r.source, "at_least", r.bracket_low_ns, n=r.trials))
        elif r.status in ("no_successes", "below_tested_range") and not pd.isna(r.bracket_high_ns):
            out.append(_point(m, r.direction, r.controller, r.source, "at_most", r.bracket_high_ns, n=r.trials))
        elif r.status == "separated" and not (pd.isna(r.bracket_low_ns) or pd.isna(r.bracket_high_ns)):
            mid = (r.bracket_low_ns + r.bracket_high_ns) / 2.0
            out.append(_point(m, r.direction, r.controller, r.source, "between", mid, r.bracket_low_ns,
                              r.bracket_high_ns, r.trials))
    return out


def _success_points(push: pd.DataFrame) -> list[dict]:
    if push.empty:
        return []
    run = push[push["trials"] > 0]
    # pool over the conditions every series that pushed in a direction ran there, so the
    # panel compares like with like (a harder condition run by one side only would bias it)
    series = run["controller"].astype(str) + "\0" + run["source"].astype(str)
    in_direction = series.groupby(run["direction"]).transform("nunique")
    in_condition = series.groupby([run["direction"], run["force_n"], run["duration_ms"]]).transform("nunique")
    g = pooled_push(run[in_condition == in_direction], ["controller", "source", "direction"])
    out = []
    for r in g.itertuples(index=False):
        low, high = wilson_interval(int(r.successes), int(r.trials))
        out.append(_point(registry.MetricId.PUSH_SUCCESS, r.direction, r.controller, r.source, "estimate",
                          r.success_rate, max(0.0, low), min(1.0, high), r.trials))
    return out


def median_interval(values, confidence: float = 0.95) -> tuple[float, float]:
    """Distribution-free interval of the median from order statistics (binomial); NaN when too few values."""
    v = np.sort(np.asarray(values, float))
    n, tail = v.size, (1 - confidence) / 2.0
    # the largest k with P(B <= k - 1) <= tail, B ~ Binomial(n, 1/2): [v_(k), v_(n + 1 - k)]
    k = 0
    while k < n // 2 and _st.binom.cdf(k, n, 0.5) <= tail:
        k += 1
    if k < 1:
        return math.nan, math.nan
    return float(v[k - 1]), float(v[n - k])


def _value_points(metric: registry.Metric, records: pd.DataFrame) -> list[dict]:
    values = metric.values(records)
    out = []
    for (group, ctrl, src), g in values.groupby(["group", "controller", "source"], sort=False):
        v = g["value"].to_numpy(float)
        if metric.centre == "median":
            centre, (low, high) = float(np.median(v)), median_interval(v)
        else:
            centre = float(v.mean())
            low, high = mean_t_interval(centre, float(v.std(ddof=1)) if v.size > 1 else math.nan, v.size)
        if not math.isnan(low) and (v >= 0).all():
            low = max(low, 0.0)   # the interval of a quantity that cannot be negative stays at or above 0
        out.append(_point(metric.id, str(group), ctrl, src, "estimate", centre, low, high, v.size))
    return out


def panel_data(tables: dict[str, pd.DataFrame], records: pd.DataFrame | None = None) -> pd.DataFrame:
    """The points of every panel: one row per metric x group x controller x source.

    ``kind`` is ``estimate`` (value with interval ``low``-``high``, NaN when undefined),
    ``at_least`` / ``at_most`` (a one-sided bound of J50) or ``between`` (J50 inside
    ``low``-``high``, a separated fit); ``n`` is the number of trials. The push panels come
    from the ``impulse_tolerance`` and ``push`` tables, the others from ``records`` (none
    without them).
    """
    empty = pd.DataFrame()
    points = _tolerance_points(tables.get("impulse_tolerance", empty)) + _success_points(tables.get("push", empty))
    if records is not None and len(records):
        for metric in registry.METRICS:
            if metric.values is not None:
                points += _value_points(metric, records)
    return pd.DataFrame(points, columns=POINT_COLUMNS)


def _groups(points: pd.DataFrame) -> list[str]:
    present = list(dict.fromkeys(points["group"]))
    dirs = [d for d in figures.DIRECTION_ORDER if d in present]
    return dirs + [g for g in present if g not in dirs]


def panel_figure(points: pd.DataFrame, metric: str, colours: dict[str, str],
                 labels: dict[tuple[str, str], str] | None = None) -> Figure:
    """One panel: ``metric``'s points per group, the series side by side, intervals as bars.

    ``labels``: legend label per (controller, source), as :func:`figures.series_labels`
    gives them (default "controller (source)").
    """
    declared = registry.metric(metric)
    ylabel, better = declared.panel_label, BETTER_TEXT[declared.better]
    mine = points[points["metric"] == metric]
    groups = _groups(mine)
    series = sorted(mine[["controller", "source"]].drop_duplicates().itertuples(index=False),
                    key=lambda p: (p[0], p[1] != "hardware", p[1]))
    names = [(labels or {}).get((ctrl, src), f"{ctrl} ({src})") for ctrl, src in series]
    place, columns, extra = legend_layout(names)
    height = PANEL_SIZE[1] + extra
    fig, ax = plt.subplots(figsize=(PANEL_SIZE[0], height))
    fig.subplots_adjust(left=PANEL_LEFT, right=PANEL_RIGHT if place == "beside" else 0.95,
                        bottom=(PANEL_BOTTOM * PANEL_SIZE[1] + extra) / height,
                        top=1 - (1 - PANEL_TOP) * PANEL_SIZE[1] / height)
    width = 0.8 / max(1, len(series))
    by_series: dict[tuple, list] = {}  # each series' points in table order, split in one pass
    for r in mine.itertuples(index=False):
        by_series.setdefault((r.controller, r.source), []).append(r)
    for k, (ctrl, src) in enumerate(series):
        colour = colours.get(ctrl, "black")
        face = colour if src == "hardware" else "white"
        label = names[k]
        points = {True: ([], [], [], []), False: ([], [], [], [])}  # by "has an interval": x, y, below, above
        last_has_ci, targets = None, []
        for r in by_series.get((ctrl, src), []):
            x = groups.index(r.group) - 0.4 + width * (k + 0.5)
            gid = f"{metric}:{ctrl}:{src}:{r.group}"
            if r.kind == "at_least" or r.kind == "at_most":
                ax.plot([x], [r.value], marker="^" if r.kind == "at_least" else "v", markersize=8, color=colour,
                        markerfacecolor=face, linestyle="none", label=label, gid=gid)
                ax.annotate(("≥ " if r.kind == "at_least" else "< ") + f"{r.value:.3g}", (x, r.value),
                            xytext=(7, 0),
                            textcoords="offset points", va="center", fontsize=8, color="#333333")
            elif r.kind == "between":
                ax.errorbar([x], [r.value], yerr=[[max(0.0, r.value - r.low)], [max(0.0, r.high - r.value)]],
                            fmt="none",
                            ecolor=colour, elinewidth=3, capsize=4, label=label, gid=gid)
            else:
                has_ci = not (math.isnan(r.low) or math.isnan(r.high))
                xs, ys, below, above = points[has_ci]
                xs.append(x), ys.append(r.value)
                below.append(max(0.0, r.value - r.low)), above.append(max(0.0, r.high - r.value))
                last_has_ci = has_ci
                note = "n = 1" if r.n == 1 else ("interval unbounded" if not has_ci and r.n > 1 else "")
                if note:
                    ax.annotate(note, (x, r.value), xytext=(5, 4), textcoords="offset points", fontsize=8,
                                color="#333333", gid="note")
            if not math.isnan(r.target):
                targets.append((r.target, x - width / 2, x + width / 2))
        # the series' points in one call per kind (with an interval, without), then its commanded values
        # over them: a call per point was half of a panel's drawing. The kind of the series' last point
        # comes last: its mark is the one the legend shows.
        if last_has_ci is not None:
            for has_ci in (not last_has_ci, last_has_ci):
                xs, ys, below, above = points[has_ci]
                if xs:
                    ax.errorbar(xs, ys, yerr=[below, above] if has_ci else None, fmt="o", color=colour,
                                markerfacecolor=face, markeredgecolor=colour, ecolor=colour, capsize=3, markersize=6,
                                label=label, gid=f"{metric}:{ctrl}:{src}")
        if targets:
            ax.hlines(*zip(*targets), colors="black", linestyles=":", gid="commanded")
    ax.set_xticks(range(len(groups)), groups, fontsize=9)
    ax.set_xlim(-0.6, len(groups) - 0.4)
    ax.tick_params(axis="y", labelsize=9)
    ax.set_ylabel(ylabel, fontsize=10)
    if metric == registry.MetricId.PUSH_SUCCESS:
        ax.set_ylim(-0.03, 1.05)
    else:
        values = np.concatenate([mine["value"].to_numpy(), mine["low"].to_numpy(), mine["high"].to_numpy()])
        top, bottom = np.nanmax(values), min(0.0, float(np.nanmin(values)))
        span = top - bottom if np.isfinite(top) and top > bottom else 1.0
        ax.set_ylim(bottom - (0.05 * span if bottom < 0 else 0.0), bottom + span * 1.15)
    # a plain text, not set_title: the title's automatic placement measures every tick label
    ax.text(0.0, 1.11, declared.label, transform=ax.transAxes, ha="left", va="bottom", fontsize=11,
            gid="title")
    ax.text(0.0, 1.03, better, transform=ax.transAxes, ha="left", va="bottom", fontsize=9,
            fontweight="bold", color="#006b4f", gid="better")
    ax.grid(axis="y", color="#e6e6e6", linewidth=0.6)
    ax.set_axisbelow(True)
    handles, labels = ax.get_legend_handles_labels()
    seen = dict(zip(labels, handles))
    if place == "beside":
        ax.legend(list(seen.values()), list(seen.keys()), loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8,
                  frameon=False, handletextpad=0.3, borderaxespad=0.2)
    else:
        fig.legend(list(seen.values()), list(seen.keys()), loc="upper left", bbox_to_anchor=(0.02, extra / height),
                   ncol=columns, fontsize=8, frameon=False, handletextpad=0.3, borderaxespad=0.0, columnspacing=1.0)
    return fig


def tradeoff_panels(tables: dict[str, pd.DataFrame], colours: dict[str, str],
                    labels: dict[tuple[str, str], str] | None = None,
                    records: pd.DataFrame | None = None) -> list[tuple[str, Figure]]:
    """The figure's panels, ``(metric, Figure)`` in registry order; metrics without data are left out."""
    points = panel_data(tables, records)
    metrics = [m for m in registry.METRIC_IDS if (points["metric"] == m).any()]
    return [(m, panel_figure(points, m, colours, labels)) for m in metrics]


CAPTION = ("Trade-offs: each panel one metric of the verdict, the controllers (filled: hardware, hollow: simulation) "
           "side by side with 95 % intervals (J50: Fieller; triangles: J50 more than / less than the tested impulse, "
           "a bound, not a point; a bar without a point: successes and failures separated, J50 lies between the two "
           "impulses; success: Wilson, pooled over the conditions all ran; means: t-interval; medians: order "
           "statistics); the better direction is marked. The verdict's own intervals are at its Holm levels")


def render_tradeoff(tables: dict[str, pd.DataFrame], fig_dir: Path, colours: dict[str, str],
                    formats=("png", "svg"), labels: dict[tuple[str, str], str] | None = None,
                    records: pd.DataFrame | None = None) -> tuple[list[dict], list[Path]]:
    """Draw the panels into ``fig_dir`` as ``tradeoff-<metric>.<fmt>`` (one file per panel and format).

    Returns the panel entries for report.html (``name``, ``metric``, ``title``, ``src``: the PNG
    as a data URI, ``alt``) and the files written in ``formats``. The PNG is drawn for the HTML
    in any case and removed again when ``formats`` does not ask for it.
    """
    fmts = tuple(dict.fromkeys(("png",) + tuple(formats)))
    entries, written = [], []
    for metric, fig in tradeoff_panels(tables, colours, labels, records):
        name = f"tradeoff-{metric}"
        paths = figures.save_figure(fig, Path(fig_dir), name, fmts)
        title = registry.label(metric)
        entries.append({"name": name, "metric": metric, "title": title, "src": html.embed_png(paths["png"]),
                        "alt": f"{title} per controller with 95 % intervals"})
        for f, path in paths.items():
            if f in formats:
                written.append(path)
            else:
                path.unlink()
    return entries, written
