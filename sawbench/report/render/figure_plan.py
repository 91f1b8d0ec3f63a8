"""The report's figures as drawing jobs, in report order, and their entries in report.html.

:func:`figure_jobs_for` lists one :class:`~sawbench.report.render.figure_jobs.FigureJob` per
figure (push grids, success against impulse, search figures, rotation, walk, power, one
trade-off panel per registry metric); :func:`figure_sections` turns the drawn figures into
the HTML's figure entries per section. Imports the metric registry and the render room.
"""
from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from sawbench.report.metrics import registry
from sawbench.report.render import figure_jobs, figures, html, search_figures, tradeoff
from sawbench.report.render import walk_power as power
from sawbench.report.render.push_grids import PushGrids


def _figure_entry(paths: dict[str, Path], name: str, caption: str, width_in: float | None = None) -> dict:
    src = html.embed_png(paths["png"]) if "png" in paths else ""
    return {"name": name, "src": src, "alt": caption, "caption": caption,
            "width_in": round(float(width_in), 2) if width_in else None}


class SharedGrids:
    """One :class:`~sawbench.report.render.push_grids.PushGrids` per process, made on first use (each drawing process has its own)."""

    def __init__(self, push: pd.DataFrame, colours: dict):
        self.push, self.colours, self._grids, self._pid = push, colours, None, None

    def figure(self, ctrl: str, src: str, label: str):
        if self._grids is None or self._pid != os.getpid():
            self._grids, self._pid = PushGrids(self.push, self.colours), os.getpid()
        return self._grids.figure(ctrl, src, label)

    def release(self) -> None:
        if self._grids is not None and self._grids.fig is not None:
            figures.plt.close(self._grids.fig)
        self._grids = None


def success_impulse_caption(tolerance: pd.DataFrame) -> str:
    """The caption of the success-against-impulse figure: says which fits are drawn, and only those."""
    pooled = tolerance[tolerance["duration_ms"].isna()] if not tolerance.empty else tolerance
    fitted = int((pooled["status"] == "ok").sum()) if not pooled.empty else 0
    text = "Success rate against impulse (successes / trials run at each impulse, pooled over durations)"
    if fitted == 0:
        return text + "; no logistic fit is drawn: no side has one (the impulse-tolerance table says why)"
    return (text + f"; the pooled logistic fit drawn for the {fitted} of {len(pooled)} series where the "
            "impulse-tolerance table gives one (status ok)")


def figure_jobs_for(tables: dict[str, pd.DataFrame], colours: dict, labels: dict | None = None,
                    records: pd.DataFrame | None = None, campaign_dirs: dict | None = None
                    ) -> list[figure_jobs.FigureJob]:
    """The report's figures as drawing jobs, in report order (see :mod:`sawbench.report.render.figure_jobs`).

    Each job names the tables it is drawn from (its cache key): a push grid its own
    controller's rows and the conditions of all (the grids share axes), the other metric
    figures their whole tables, a trade-off panel its metric's points.
    """
    Job = figure_jobs.FigureJob
    jobs = []
    p = tables["push"]
    if not p.empty:
        axes = p[["direction", "force_n", "duration_ms"]].drop_duplicates().sort_values(
            ["direction", "force_n", "duration_ms"]).reset_index(drop=True)
        grids = SharedGrids(p, colours)
        for ctrl, src in figures._series(p):
            label = figures._label(labels, ctrl, src)
            mine = p[(p["controller"] == ctrl) & (p["source"] == src)]
            jobs.append(Job("push", figures.safe_name("push-grid", ctrl, src),
                            lambda ctrl=ctrl, src=src, label=label: (grids.figure(ctrl, src, label), {}),
                            (mine, axes, colours.get(ctrl), label), cost=4.0, reused=True, release=grids.release,
                            info={"caption": f"Push success grid, {label}: successes/trials run per force and "
                                             "duration; hatched: not run (stop rule); plain white: pending or "
                                             "not tested"}))
        if (p["trials"] > 0).any():
            jobs.append(Job("tolerance", "push-success-impulse",
                            lambda: (figures.success_impulse_figure(p, tables["impulse_tolerance"], colours, labels),
                                     {}),
                            (p, tables["impulse_tolerance"], colours, labels), cost=3.0,
                            info={"caption": success_impulse_caption(tables["impulse_tolerance"])}))
        jobs.extend(search_figures.search_jobs(records, tables["impulse_tolerance"], labels))
    if (tables["rotation"]["trials"] > 0).any() if not tables["rotation"].empty else False:
        jobs.append(Job("rotation", "rotation", lambda: (figures.rotation_figure(tables["rotation"], colours, labels), {}),
                        (tables["rotation"], colours, labels), cost=1.5,
                        info={"caption": "Lateral drift and |angular error| per rotation duration (error bars: "
                                         "sample std; none for a single trial, marked n = 1)"}))
    if (not tables["velocity"].empty and (tables["velocity"]["trials"] > 0).any()) or not tables["energy"].empty:
        jobs.append(Job("walk", "walk",
                        lambda: (figures.walk_figure(tables["velocity"], tables["energy"], colours, labels), {}),
                        (tables["velocity"], tables["energy"], colours, labels), cost=2.0,
                        info={"caption": "Distance walked, mean velocity and positive work per metre (error bars: "
                                         "sample std; none for a single trial, marked n = 1)"}))
    if records is not None:
        def draw_power():
            traces = power.walk_power_traces(records, campaign_dirs)
            info = {"power_note": power.note(records, traces)}
            if not traces:
                return None, info
            return power.power_figure(traces, colours, labels), {**info, "caption": power.caption(traces)}

        jobs.append(Job("power", "power", draw_power, None, cost=1.0))
    points = tradeoff.panel_data(tables, records)
    for metric in registry.METRIC_IDS:
        mine = points[points["metric"] == metric]
        if mine.empty:
            continue
        title = registry.label(metric)
        jobs.append(Job("tradeoff", f"tradeoff-{metric}",
                        lambda metric=metric: (tradeoff.panel_figure(points, metric, colours, labels), {}),
                        (mine, colours, labels), cost=1.0,
                        info={"metric": metric, "title": title,
                              "alt": f"{title} per controller with 95 % intervals"}))
    return jobs


def figure_sections(drawn: list[figure_jobs.DrawnFigure], jobs: list[figure_jobs.FigureJob], formats
                     ) -> tuple[dict, list[dict], list[Path]]:
    """The figure entries of report.html per section, the trade-off panels, and the files kept.

    The PNG of every figure is embedded; files in formats not asked for are removed.
    """
    out = {"push": [], "tolerance": [], "rotation": [], "walk": [], "power": [], "power_note": ""}
    panels, written = [], []
    for job, fig in zip(jobs, drawn):
        if job.section == "power":
            out["power_note"] = fig.info.get("power_note", "")
        if not fig.paths:
            continue
        if job.section == "tradeoff":
            panels.append({"name": job.name, "metric": fig.info["metric"], "title": fig.info["title"],
                           "src": html.embed_png(fig.paths["png"]), "alt": fig.info["alt"]})
        else:
            out[job.section].append(_figure_entry(fig.paths, job.name, fig.info["caption"], fig.width_in))
        for f, path in fig.paths.items():
            if f in formats:
                written.append(path)
            else:
                path.unlink()
    # the metric figures first, then the panels (as the files were listed before)
    written.sort(key=lambda p: p.name.startswith("tradeoff-"))
    return out, panels, written
