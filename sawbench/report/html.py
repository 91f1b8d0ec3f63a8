"""Renders ``report.html`` from the jinja2 templates: one self-contained file (figures
embedded as base64 PNG, CSS inline, no script, no external resource) that opens offline
and prints.

Templates are looked up, in order, in a caller-given directory and then the shared
template folders of :mod:`sawbench.templating` (the repository's ``reports/templates/``
in a checkout, ``sawbench/_templates`` in an installed package).
"""
from __future__ import annotations

import base64
import math
from pathlib import Path

import jinja2
import pandas as pd

from sawbench.errors import SawbenchError
from sawbench.templating import template_dirs

TEMPLATE = "report.html.j2"


def template_search_path(template_dir: Path | None = None) -> list[str]:
    """Directories the report templates are loaded from, in priority order."""
    paths: list[Path] = []
    if template_dir is not None:
        paths.append(Path(template_dir))
    paths += template_dirs()
    return [str(p) for p in paths]


def fmt(value, digits: int = 3) -> str:
    """Display a number with ``digits`` significant digits; undefined values as an en dash."""
    if value is None or value is pd.NA:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int,)) and not isinstance(value, bool):
        return str(value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(v):
        return "–"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if v.is_integer() and abs(v) < 1e6:
        return str(int(v))
    return f"{v:.{digits}g}"


def fmt_p(value) -> str:
    """p-values: three significant digits, '< 0.001' below that."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return "–"
    if math.isnan(v):
        return "–"
    return "< 0.001" if v < 0.001 else f"{v:.3g}"


def html_table(table: pd.DataFrame, columns: list[tuple[str, str]], p_columns=("p_value", "p_value_holm"),
               max_rows: int | None = None) -> dict:
    """A table for the template: header labels and formatted rows (``columns``: (col, label))."""
    cols = [(c, label) for c, label in columns if c in table.columns]
    shown = table if max_rows is None else table.head(max_rows)
    rows = []
    for rec in shown[[c for c, _ in cols]].itertuples(index=False):
        rows.append([fmt_p(v) if c in p_columns else fmt(v) for (c, _), v in zip(cols, rec)])
    return {"header": [label for _, label in cols], "rows": rows, "total": len(table),
            "truncated": max_rows is not None and len(table) > max_rows}


def embed_png(path: Path) -> str:
    """A ``data:`` URI holding the PNG at ``path``."""
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode("ascii")


def render_report(context: dict, template_dir: Path | None = None) -> str:
    """Render the report template with ``context`` (see build.py for its keys)."""
    search = template_search_path(template_dir)
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(search), autoescape=True,
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    env.filters["num"] = fmt
    env.filters["pval"] = fmt_p
    try:
        template = env.get_template(TEMPLATE)
    except jinja2.TemplateNotFound as exc:
        raise SawbenchError(f"report template {TEMPLATE!r} not found; searched: {', '.join(search) or 'nothing'}") from exc
    return template.render(**context)
