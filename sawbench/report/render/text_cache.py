"""An Agg canvas that rasterises each distinct text once per process and reuses the pixels.

Most of the time of drawing a report figure goes to its text: matplotlib's Agg renderer
lays out and rasterises every glyph of every label anew (tick labels, the cell labels of
the push grids, legends), although a report draws the same strings ("0.5", "5/5",
"duration (ms)") hundreds of times at the same font and size. :class:`TextCachingCanvas`
draws with a renderer whose ``draw_text`` keeps the coverage bitmap of a string (font,
size, angle, resolution) and composites it in one call the next time, and whose text
metrics (what matplotlib's layout asks of every label) are kept per process too, not per
renderer as matplotlib keeps them.

The report draws most figures in forked processes, whose caches end with them:
:func:`mark` and :func:`added_since` give what a process learned after a point, and
:func:`merge` adds it to this process's caches, so the next report's forked processes
start with the strings the last one rasterised.

The only difference to the stock renderer is that a string is placed on whole pixels
(matplotlib places it to 1/64 pixel): at most half a pixel, invisible at the report's
resolution. Math text, unantialiased text, and any matplotlib whose private text API
differs from the one this was written against are drawn by the stock code
(:data:`ENABLED` is False then), so the output is never worse than matplotlib's own.
"""
from __future__ import annotations

import math
import threading
from collections import OrderedDict

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.font_manager import fontManager, get_font

try:  # private API of matplotlib >= 3.11 (glyph-by-glyph rendering); checked once here
    from matplotlib.backends.backend_agg import get_hinting_flag
    from matplotlib.ft2font import RenderMode

    ENABLED = all(hasattr(RendererAgg, name) for name in ("_prepare_font", "_draw_text_glyphs_and_boxes")) \
        and hasattr(__import__("matplotlib.ft2font", fromlist=["FT2Font"]).FT2Font, "_render_glyph") \
        and hasattr(fontManager, "_find_fonts_by_props")
except ImportError:  # another matplotlib: the stock renderer draws all text
    ENABLED = False

#: Most strings kept (LRU); a report needs a few thousand.
MAX_ENTRIES = 8192

#: Renderers kept per thread, one per pixel size and resolution.
MAX_RENDERERS = 8

_CACHE: OrderedDict = OrderedDict()
_METRICS: OrderedDict = OrderedDict()  # (width, height, descent) of plain text, by font, size and resolution
_LOCK = threading.Lock()  # the cache is shared by the threads of a process; each thread has its renderers
_MISSING = object()


def _font_key(prop, dpi: float) -> tuple:
    """What decides how a plain string is measured and drawn, but the string itself.

    The font files matplotlib resolves ``prop`` to (as the renderer's ``_prepare_font``
    does: through the rcParams font lists and the font manager's fonts), their size, the
    resolution, the hinting and the rcParams that ``get_font`` reads.
    """
    rc = matplotlib.rcParams
    # plain (path, face) pairs: matplotlib's FontPath does not survive pickling, and keys cross processes
    fonts = tuple((str(f), getattr(f, "face_index", 0)) for f in fontManager._find_fonts_by_props(prop))
    return (fonts, prop.get_size_in_points(), float(dpi), get_hinting_flag(),
            rc["text.hinting_factor"], rc["text.kerning_factor"], rc["font.enable_last_resort"])


def _key(s: str, prop, angle: float, dpi: float, mtext) -> tuple:
    features = mtext.get_fontfeatures() if mtext is not None and hasattr(mtext, "get_fontfeatures") else None
    language = mtext.get_language() if mtext is not None and hasattr(mtext, "get_language") else None
    return (s, _font_key(prop, dpi), float(angle), None if features is None else tuple(features), language)


def _rasterise(renderer: RendererAgg, s: str, prop, angle: float, mtext):
    """(coverage uint8 array, column offset, row offset) of ``s`` drawn with its origin at (0, 0).

    Rows run downwards from the origin; glyphs that overlap combine as the renderer would
    blend them one over the other (1 - (1 - a)(1 - b)).
    """
    font = renderer._prepare_font(prop)
    items = font._layout(
        s, flags=get_hinting_flag(),
        features=mtext.get_fontfeatures() if mtext is not None else None,
        language=mtext.get_language() if mtext is not None else None)
    size = prop.get_size_in_points()
    cos, sin = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    matrix = (0x10000 * np.array([[cos, -sin], [sin, cos]])).round().astype(int)
    glyphs = []
    for item in items:
        ft = item.ft_object
        ft.set_size(size, renderer.dpi)
        dx, dy = item.x, item.y
        ft._set_transform(matrix, [round(0x40 * (dx * cos - dy * sin)), round(0x40 * (dx * sin + dy * cos))])
        bitmap = ft._render_glyph(item.glyph_index, get_hinting_flag(), RenderMode.NORMAL)
        buf = np.asarray(bitmap.buffer)
        if buf.size:
            glyphs.append((buf.copy(), int(bitmap.left), -int(bitmap.top)))  # row offset downwards
    if not glyphs:
        return None
    c0 = min(c for _, c, _ in glyphs)
    r0 = min(r for _, _, r in glyphs)
    c1 = max(c + b.shape[1] for b, c, _ in glyphs)
    r1 = max(r + b.shape[0] for b, _, r in glyphs)
    free = np.ones((r1 - r0, c1 - c0), dtype=np.float32)  # 1 - coverage
    for b, c, r in glyphs:
        free[r - r0:r - r0 + b.shape[0], c - c0:c - c0 + b.shape[1]] *= 1.0 - b.astype(np.float32) / 255.0
    cover = np.rint((1.0 - free) * 255.0).astype(np.uint8)
    return cover, c0, r0


_HEIGHTS: dict = {}


def _font_heights(prop, dpi: float):
    """(ascent, descent, line gap) in pixels of the font of ``prop``, as matplotlib's text layout computes
    them from the font's OS/2 (else hhea) table; None when the font has neither."""
    key = _font_key(prop, dpi)
    if key not in _HEIGHTS:
        font = get_font(fontManager._find_fonts_by_props(prop))
        found = None
        for table_name, gap_key, ascent_key, descent_key in (
                ("OS/2", "sTypoLineGap", "sTypoAscender", "sTypoDescender"), ("hhea", "lineGap", "ascent", "descent")):
            table = font.get_sfnt_table(table_name)
            if table is None:
                continue
            scale = 1 / font.get_sfnt_table("head")["unitsPerEm"] * prop.get_size_in_points() * dpi / 72
            found = (table[ascent_key] * scale, -table[descent_key] * scale, table[gap_key] * scale)
            break
        _HEIGHTS[key] = found
    return _HEIGHTS[key]


def _remember(cache: OrderedDict, key, value) -> None:
    with _LOCK:
        cache[key] = value
        while len(cache) > MAX_ENTRIES:
            cache.popitem(last=False)


def mark() -> tuple[frozenset, frozenset]:
    """The strings the caches hold now, for :func:`added_since`."""
    with _LOCK:
        return frozenset(_CACHE), frozenset(_METRICS)


def added_since(before: tuple[frozenset, frozenset]) -> dict:
    """The entries added to the caches since :func:`mark` returned ``before`` (picklable)."""
    with _LOCK:
        return {"text": [(k, v) for k, v in _CACHE.items() if k not in before[0]],
                "metrics": [(k, v) for k, v in _METRICS.items() if k not in before[1]]}


def merge(entries: dict | None) -> None:
    """Add entries of :func:`added_since` (from another process) to this process's caches."""
    for name, cache in (("text", _CACHE), ("metrics", _METRICS)):
        for key, value in (entries or {}).get(name, ()):
            _remember(cache, key, value)


class TextCachingRenderer(RendererAgg):
    """:class:`RendererAgg` whose plain text and its metrics come from per-process caches."""

    def get_text_width_height_descent(self, s, prop, ismath):
        # docstring inherited; plain text only (math and TeX as matplotlib measures them)
        if ismath or not ENABLED:
            return super().get_text_width_height_descent(s, prop, ismath)
        key = (s, _font_key(prop, self.dpi))  # what the stock method reads
        with _LOCK:
            found = _METRICS.get(key)
            if found is not None:
                _METRICS.move_to_end(key)
        if found is None:
            found = super().get_text_width_height_descent(s, prop, ismath)
            _remember(_METRICS, key, found)
        return found

    def _get_font_height_metrics(self, prop):
        # asked by matplotlib's text layout for every text it measures; the font tables read once per font
        found = _font_heights(prop, self.dpi) if ENABLED else None
        return found if found is not None else (None, None, None)

    def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
        # docstring inherited
        if ismath or not ENABLED or not gc.get_antialiased():
            return super().draw_text(gc, x, y, s, prop, angle, ismath=ismath, mtext=mtext)
        key = _key(s, prop, angle, self.dpi, mtext)
        with _LOCK:
            entry = _CACHE.get(key, _MISSING)
            if entry is not _MISSING:
                _CACHE.move_to_end(key)
        if entry is _MISSING:
            entry = _rasterise(self, s, prop, angle, mtext)
            _remember(_CACHE, key, entry)
        if entry is None:  # nothing visible (spaces)
            return None
        cover, c0, r0 = entry
        # the origin on whole pixels: x to the right, y downwards from the top (as matplotlib passes y)
        col = round(x) + c0
        top = int(self.height) - round(self.height - y) + r0
        self._renderer.draw_text_image(cover, col, top + cover.shape[0], 0, gc)
        return None


_POOL = threading.local()


class TextCachingCanvas(FigureCanvasAgg):
    """A :class:`FigureCanvasAgg` drawing with :class:`TextCachingRenderer` (PNG and the RGBA buffer).

    Canvases of the same pixel size and resolution share one renderer per thread (a figure
    is drawn on a cleared renderer in any case): matplotlib keeps the text metrics it
    measured per renderer, so the figures of a report also share those. So read a canvas's
    pixels right after drawing it (as :func:`sawbench.report.render.figures.write_png` does), not
    after drawing another figure of the same size.
    """

    def get_renderer(self):
        # docstring inherited
        w, h = self.get_width_height(physical=True)
        key = w, h, self.figure.dpi
        if self._lastKey != key:
            pool = getattr(_POOL, "renderers", None)
            if pool is None:
                pool = _POOL.renderers = OrderedDict()
            renderer = pool.pop(key, None) or TextCachingRenderer(w, h, self.figure.dpi)
            pool[key] = renderer
            while len(pool) > MAX_RENDERERS:
                pool.popitem(last=False)
            self.renderer = renderer
            self._lastKey = key
        return self.renderer


def clear() -> None:
    """Forget every rasterised string and pooled renderer (e.g. after the fonts changed)."""
    with _LOCK:
        _CACHE.clear()
        _METRICS.clear()
    getattr(_POOL, "renderers", {}).clear()


__all__ = ["ENABLED", "MAX_ENTRIES", "TextCachingCanvas", "TextCachingRenderer", "added_since", "clear", "mark",
           "merge"]
