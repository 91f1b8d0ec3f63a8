"""The report's figures as drawing jobs: cached by their inputs, drawn by every free core.

Each figure of a report (a push grid per controller and source, success against impulse,
rotation, walk, power, one trade-off panel per metric) is a :class:`FigureJob`: a name, a
function that returns the matplotlib Figure, and the tables it is drawn from.

Cache: the key of a figure is a SHA-256 of its inputs (each table's values, columns and
dtypes; colours and legend labels), the file formats, the resolution, the versions of
sawbench and matplotlib and the source of the modules that draw. It is written with the
files into ``figures/.figure-cache.json``; a later report into the same folder whose
figure has the same key reuses the files (the PNG embedded in report.html is read back)
instead of drawing it again. So a report re-run with no new records redraws nothing, and
a changed record redraws the figures that show it (its controller's push grid, the
success-against-impulse figure and the push panels, say) and no other. The power figure
is drawn from motor logs on disk and is never cached.

Drawing: the jobs not in the cache are drawn largest first from one shared queue, by
forked processes (one fewer than the CPUs, at most ``MAX_CHILDREN``) while the report's
process computes the verdict and the tables, and then by the report's process too
(:meth:`Drawing.finish`). The files are the same bytes whichever process draws them; the
text a child rasterised is kept by the report's process (:mod:`sawbench.report.render.text_cache`),
so the next report's children draw it from the cache. A
figure a child did not deliver (the child died) is drawn in the report's process; without
``fork`` everything is drawn there (:mod:`sawbench.report.render.background`).
"""
from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd

import sawbench
from sawbench.report.render import background
from sawbench.report.render import figures
from sawbench.report.render import text_cache

#: The cache's file in the figures folder.
MANIFEST = ".figure-cache.json"
#: Most drawing processes forked besides the report's own.
MAX_CHILDREN = 3
#: Least drawing (in job cost units: a trade-off panel is 1) worth forking a process for.
MIN_FORK_COST = 2.0
#: Modules whose code decides what a figure looks like (their source is part of every key).
_DRAWING_MODULES = ("figures.py", "tradeoff.py", "walk_power.py", "figure_jobs.py", "text_cache.py", "search_figures.py")


@dataclass
class FigureJob:
    """One figure of the report.

    ``draw`` returns the Figure, or None when there is nothing to draw, and a dict of
    fields for the report (e.g. a caption computed while drawing); ``inputs`` is what the
    figure is drawn from (hashed into the cache key; None: never cached); ``cost`` orders
    the drawing (largest first). ``release``, when given, is called once all figures are
    drawn: a job whose ``draw`` returns a Figure it reuses for other jobs (``reused``;
    it is then not closed after saving) frees it there.
    """

    section: str
    name: str
    draw: Callable[[], tuple[Any, dict]]
    inputs: tuple | None
    cost: float = 1.0
    info: dict = field(default_factory=dict)
    reused: bool = False
    release: Callable[[], None] | None = None


@dataclass
class DrawnFigure:
    """A drawn (or cached) figure: its files by format, width in inches and report fields."""

    name: str
    paths: dict[str, Path]
    width_in: float | None
    info: dict
    cached: bool = False


# -- cache keys ----------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def _salt() -> bytes:
    h = hashlib.sha256()
    h.update(f"sawbench {sawbench.__version__} matplotlib {matplotlib.__version__} dpi {figures.DPI}".encode())
    here = Path(__file__).resolve().parent
    for name in _DRAWING_MODULES:
        h.update((here / name).read_bytes())
    return h.digest()


def _feed(h, value) -> None:
    """Add ``value`` to the hash ``h``: tables by their values, columns and dtypes; the rest by repr."""
    if isinstance(value, pd.DataFrame):
        h.update(repr([(str(c), str(t)) for c, t in value.dtypes.items()]).encode())
        h.update(str(len(value)).encode())
        if len(value) and len(value.columns):
            h.update(pd.util.hash_pandas_object(value, index=False).to_numpy().tobytes())
    elif isinstance(value, pd.Series):
        _feed(h, value.to_frame())
    elif isinstance(value, np.ndarray):
        h.update(repr((value.dtype.str, value.shape)).encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, dict):
        h.update(b"{")
        for k in sorted(value, key=repr):
            h.update(repr(k).encode())
            _feed(h, value[k])
        h.update(b"}")
    elif isinstance(value, (list, tuple)):
        h.update(b"[")
        for v in value:
            _feed(h, v)
        h.update(b"]")
    else:
        h.update(repr(value).encode())


def figure_key(job: FigureJob, formats) -> str | None:
    """The cache key of ``job`` drawn in ``formats`` (None for a job that is never cached)."""
    if job.inputs is None:
        return None
    h = hashlib.sha256(_salt())
    _feed(h, (job.section, job.name, tuple(formats), job.inputs))
    return h.hexdigest()


def _read_manifest(fig_dir: Path) -> dict:
    try:
        doc = json.loads((fig_dir / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return doc.get("figures", {}) if isinstance(doc, dict) and isinstance(doc.get("figures"), dict) else {}


def _write_manifest(fig_dir: Path, entries: dict) -> None:
    path = fig_dir / MANIFEST
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps({"figures": entries}, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _cached(entry: dict | None, key: str | None, fig_dir: Path, kept: tuple) -> DrawnFigure | None:
    if key is None or not isinstance(entry, dict) or entry.get("key") != key:
        return None
    paths = {f: fig_dir / entry["files"][f] for f in kept if f in entry.get("files", {})}
    if set(paths) != set(kept) or not all(p.is_file() for p in paths.values()):
        return None
    return DrawnFigure(entry.get("name", ""), paths, entry.get("width_in"), dict(entry.get("info") or {}), True)


# -- drawing -------------------------------------------------------------------------------------


def _draw(job: FigureJob, fig_dir: Path, fmts: tuple) -> DrawnFigure:
    fig, info = job.draw()
    if fig is None:
        return DrawnFigure(job.name, {}, None, {**job.info, **info})
    width_in = float(fig.get_size_inches()[0])
    paths = figures.save_figure(fig, fig_dir, job.name, fmts, close=not job.reused)
    return DrawnFigure(job.name, paths, width_in, {**job.info, **info})


class _Counter:
    """The next job to draw, shared by the processes that draw (a lock and an int in shared memory)."""

    def __init__(self):
        methods = multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("fork" if "fork" in methods else None)
        self._value = ctx.Value("i", 0)

    def take(self) -> int:
        with self._value.get_lock():
            i = self._value.value
            self._value.value = i + 1
        return i


class Drawing:
    """The figures of one report being drawn (see the module docstring).

    Created before the report's other work: it takes what the cache holds and forks the
    drawing processes. :meth:`finish` draws the rest here and returns every figure in job
    order; :meth:`cancel` stops the children.
    """

    def __init__(self, jobs: list[FigureJob], fig_dir: Path, formats, parallel: bool = True):
        self.jobs, self.fig_dir = list(jobs), Path(fig_dir)
        self.formats = tuple(formats)
        # PNG is always made: it is what the HTML embeds
        self.fmts = tuple(dict.fromkeys(("png",) + self.formats))
        self.fig_dir.mkdir(parents=True, exist_ok=True)
        manifest = _read_manifest(self.fig_dir)
        self.keys = [figure_key(j, self.fmts) for j in self.jobs]
        self.done: dict[int, DrawnFigure] = {}
        for i, (job, key) in enumerate(zip(self.jobs, self.keys)):
            hit = _cached(manifest.get(job.name), key, self.fig_dir, self.fmts)
            if hit is not None:
                hit.name, hit.info = job.name, {**job.info, **hit.info}
                self.done[i] = hit
        pending = [i for i in range(len(self.jobs)) if i not in self.done]
        self.queue = sorted(pending, key=lambda i: -self.jobs[i].cost)  # largest first
        self._counter = _Counter()
        # a process of its own only pays for more than one small figure's drawing
        worth = sum(self.jobs[i].cost for i in self.queue) > MIN_FORK_COST
        n_children = min(len(self.queue), max(0, (os.cpu_count() or 1) - 1), MAX_CHILDREN) if parallel and worth else 0
        self._children = [background.start(self._child_work, True) for _ in range(n_children)]
        self._children = [c for c in self._children if c.forked]

    def _work(self) -> list[tuple[int, DrawnFigure]]:
        out = []
        try:
            while True:
                k = self._counter.take()
                if k >= len(self.queue):
                    return out
                i = self.queue[k]
                out.append((i, _draw(self.jobs[i], self.fig_dir, self.fmts)))
        finally:
            self._release()

    def _child_work(self) -> tuple[list, dict]:
        """A drawing process's figures, and the text it rasterised (which the report's process keeps)."""
        before = text_cache.mark()
        drawn = self._work()
        return drawn, text_cache.added_since(before)

    def _release(self) -> None:
        for job in self.jobs:
            if job.release is not None:
                job.release()

    def cancel(self) -> None:
        """Stop the drawing processes (the report failed elsewhere)."""
        for c in self._children:
            c.cancel()
        self._children = []

    def finish(self) -> list[DrawnFigure]:
        """Draw what is left here, collect the children's figures, update the cache; figures in job order."""
        try:
            for i, drawn in self._work():
                self.done[i] = drawn
            for c in self._children:
                figures_drawn, learned = c.result()
                text_cache.merge(learned)  # the next report's drawing processes start with this text
                for i, drawn in figures_drawn:
                    self.done[i] = drawn
        except BaseException:
            self.cancel()
            raise
        self._children = []
        lost = [i for i in range(len(self.jobs)) if i not in self.done]
        try:
            for i in lost:  # anything a child did not deliver
                self.done[i] = _draw(self.jobs[i], self.fig_dir, self.fmts)
        finally:
            self._release()
        out = [self.done[i] for i in range(len(self.jobs))]
        entries = {}
        for key, drawn in zip(self.keys, out):
            if key is not None and drawn.paths:
                files = {f: p.name for f, p in drawn.paths.items()}
                entries[drawn.name] = {"name": drawn.name, "key": key, "files": files, "width_in": drawn.width_in,
                                       "info": drawn.info}
        _write_manifest(self.fig_dir, entries)
        return out

    @property
    def redrawn(self) -> list[str]:
        """Names of the figures drawn (not taken from the cache) so far."""
        return [d.name for d in self.done.values() if not d.cached and d.paths]


__all__ = ["DrawnFigure", "Drawing", "FigureJob", "MANIFEST", "figure_key"]
