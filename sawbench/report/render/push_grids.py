"""The push success grids: one heat-map per controller and source, successes over trials run per
force and duration, per direction; hatching marks conditions the stop rule left unrun.

:class:`PushGrids` draws every grid on one shared figure (same axes for all series, redrawn
cell by cell), :func:`push_grid_figure` one grid on its own figure. Imports the render room's
figure constants (:mod:`sawbench.report.render.figures`).
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.spines import Spine

from sawbench.report.render.figures import (A4_PRINT_WIDTH_IN, CELL_FONT_PT, NOT_RUN_HATCH, SUCCESS_CMAP,
                                            _directions)

def _cell_text(row) -> tuple[str, str]:
    """(kind, label) of one push-grid cell: run, not_run, pending or untested."""
    extra = []
    if row is not None and row["not_run"] > 0:
        extra.append(f"+{int(row['not_run'])} not run")
    if row is not None and row["pending"] > 0:
        extra.append(f"+{int(row['pending'])} pending")
    if row is not None and row["trials"] > 0:
        return "run", "\n".join([f"{int(row['successes'])}/{int(row['trials'])}"] + extra)
    if row is not None and row["not_run"] > 0:
        return "not_run", "\n".join(["0 run"] + [e.lstrip("+") for e in extra])
    if row is not None and row["pending"] > 0:
        return "pending", f"{int(row['pending'])} pending"
    return "untested", "not tested"


def push_grid_figure(push: pd.DataFrame, controller: str, source: str, colours: dict[str, str],
                     label: str | None = None) -> Figure:
    """Success-rate grid per direction (rows: force, columns: duration) for one controller.

    A cell with run trials is coloured by its success rate and labelled successes/trials
    (plus the trials not run because of the stop rule, and those still pending). A cell
    with nothing run is white: hatched when the stop rule skipped it ("not run"), plain
    with "pending" when its trials await a record, plain with "not tested" when the
    controller never had it planned; none of these can read as 0 %. The axes are the
    union of conditions over all controllers, so grids line up. Two panels a row, drawn
    at A4 print width so the cell labels print at ``CELL_FONT_PT``.
    """
    return PushGrids(push, colours).figure(controller, source, label)


class PushGrids:
    """The push grids of one push table, drawn on one Figure reused for every controller.

    The grids of all controllers share their layout (the axes are the union of the
    conditions), so the figure, its panels, ticks and colour bar are built once and
    :meth:`figure` only replaces the cells (colours, labels, not-run patches) and the title:
    the result is the same image as a figure built from scratch (:func:`push_grid_figure`),
    at a fraction of the cost. The returned Figure is the same object on every call: save
    it before asking for the next grid.

    Its PNG is drawn in two layers (:meth:`draw_png`): what all grids share (frames, ticks,
    axis labels, panel titles, colour bar) is drawn once per resolution and kept as pixels;
    each grid then draws only its cells, their labels, the frames over the cells and its
    title on a copy of those pixels.
    """

    def __init__(self, push: pd.DataFrame, colours: dict[str, str]):
        self.push, self.colours = push, colours
        self.fig: Figure | None = None
        self.panels: list = []   # (axes, direction, forces, durations, image)
        self._background = None  # (canvas size and dpi, saved pixels) of the shared layer

    def _build(self, mine: pd.DataFrame) -> None:
        push = self.push
        dirs = _directions(push["direction"])
        ncols = min(2, len(dirs))
        nrows = -(-len(dirs) // ncols)
        width = A4_PRINT_WIDTH_IN
        height = 2.55 * nrows + 0.75
        fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False)
        # Fixed margins: constrained layout would triple the drawing time of a report.
        fig.subplots_adjust(left=0.62 / width, right=1 - 0.95 / width, bottom=0.5 / height,
                            top=1 - 0.55 / height, wspace=0.3, hspace=0.55 * 3 / (2.55 * nrows))
        cmap = plt.get_cmap(SUCCESS_CMAP)
        image = None
        for k, ax in enumerate(axes.flat):
            if k >= len(dirs):
                ax.remove()  # no empty panel
                continue
            d = dirs[k]
            all_d = push[push["direction"] == d]
            forces = sorted(all_d["force_n"].unique())
            durations = sorted(all_d["duration_ms"].unique())
            grid = self._cells(ax, mine[mine["direction"] == d], forces, durations, cmap)
            image = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=0, vmax=1, origin="lower", aspect="auto")
            self.panels.append((ax, d, forces, durations, image))
            ax.set_xticks(range(len(durations)), [f"{t:g}" for t in durations])
            ax.set_yticks(range(len(forces)), [f"{f:g}" for f in forces])
            ax.tick_params(labelsize=8)
            ax.set_xlabel("duration (ms)", fontsize=8)
            ax.set_ylabel("force (N)", fontsize=8)
            ax.set_title(f"push {d}", fontsize=9)
        if image is not None:
            cax = fig.add_axes((1 - 0.72 / width, 0.5 / height, 0.14 / width, 1 - 1.05 / height))
            fig.colorbar(image, cax=cax, label="success rate")
            cax.tick_params(labelsize=8)
        self.fig = fig
        fig.sawbench_draw_png = self.draw_png  # write_png draws this figure in two layers

    def _own_artists(self) -> list:
        """What differs between grids, in drawing order: per panel the cells, not-run patches and
        the frame (drawn again over the cells), their labels; then the title."""
        out = []
        for ax, *_rest, image in self.panels:
            out += [image, *ax.patches, *ax.spines.values(), *ax.texts]
        return out + ([self.fig._suptitle] if self.fig._suptitle is not None else [])

    def draw_png(self, canvas) -> None:
        """Draw the current grid into ``canvas`` (the figure's Agg canvas) for a PNG: the shared
        layer from its saved pixels (drawn first when the size or resolution is new), the rest on it."""
        fig = self.fig
        key = (canvas.get_width_height(physical=True), fig.dpi)
        own = self._own_artists()
        cells = [a for a in own if not isinstance(a, Spine)]
        if self._background is None or self._background[0] != key:
            for a in cells:
                a.set_visible(False)
            try:
                canvas.draw()
            finally:
                for a in cells:
                    a.set_visible(True)
            self._background = (key, canvas.get_renderer().copy_from_bbox(fig.bbox))
        renderer = canvas.get_renderer()
        renderer.restore_region(self._background[1])
        for a in own:
            a.draw(renderer)

    @staticmethod
    def _cells(ax, sub: pd.DataFrame, forces, durations, cmap, texts: list | None = None) -> np.ndarray:
        """Draw the cell labels and not-run patches of one panel; the success rates to colour it by.

        ``texts``: the panel's cell labels from a previous fill, in cell order (updated in place:
        creating a text costs more than changing one).
        """
        grid = np.full((len(forces), len(durations)), np.nan)
        cells = {(r["force_n"], r["duration_ms"]): r for r in sub.to_dict("records")}
        labels = iter(texts) if texts is not None else None
        for i, f in enumerate(forces):
            for j, t in enumerate(durations):
                row = cells.get((f, t))
                kind, text = _cell_text(row)
                if kind == "run":
                    grid[i, j] = row["success_rate"]
                    shade = cmap(row["success_rate"])
                    ink = "black" if (0.299 * shade[0] + 0.587 * shade[1] + 0.114 * shade[2]) > 0.5 else "white"
                else:
                    ink = "#222222"
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="white", edgecolor="#555555",
                                           hatch=NOT_RUN_HATCH if kind == "not_run" else None,
                                           linestyle=":" if kind == "pending" else "-",
                                           linewidth=0.6 if kind == "pending" else 0, gid=kind))
                if labels is None:
                    ax.text(j, i, text, ha="center", va="center", fontsize=CELL_FONT_PT, color=ink,
                            gid="cell-label", linespacing=1.05)
                else:
                    label = next(labels)
                    label.set_text(text)
                    label.set_color(ink)
        return grid

    def figure(self, controller: str, source: str, label: str | None = None) -> Figure:
        """The grid of ``controller`` (``source``): the shared Figure, filled with its cells."""
        push = self.push
        mine = push[(push["controller"] == controller) & (push["source"] == source)]
        if self.fig is None:
            self._build(mine)
        else:
            cmap = plt.get_cmap(SUCCESS_CMAP)
            for ax, d, forces, durations, image in self.panels:
                for artist in list(ax.patches):
                    artist.remove()
                image.set_data(np.ma.masked_invalid(self._cells(ax, mine[mine["direction"] == d], forces, durations,
                                                               cmap, texts=list(ax.texts))))
        self.fig.suptitle(label or f"{controller} ({source})", color=self.colours.get(controller, "black"),
                          fontweight="bold", fontsize=10)
        return self.fig


__all__ = ["PushGrids", "push_grid_figure"]
