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
import re
from pathlib import Path

import jinja2
import numpy as np
import pandas as pd

from sawbench.errors import SawbenchError
from sawbench.templating import template_dirs

TEMPLATE = "report.html.j2"
_NUMBER_RUNS = re.compile(r"\d+(?:\.\d+)?|\D+")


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


#: Column name -> table header, with its unit. Every HTML table takes its headers from here.
HEADERS = {
    "controller": "controller", "source": "source", "direction": "direction",
    "force_n": "force (N)", "duration_ms": "duration (ms)", "impulse_ns": "impulse (N·s)",
    "trials": "trials run", "successes": "successes", "success_rate": "success rate",
    "ci_low": "95 % CI low", "ci_high": "95 % CI high", "planned": "planned",
    "not_run": "not run (stop rule)", "pending": "pending", "excluded": "aborted or invalid",
    "status": "status", "levels": "impulse levels",
    "impulse_ns_50": "J50 (N·s)", "impulse_ns_90": "J90 (N·s)",
    "ci90_low": "J90 95 % low (N·s)", "ci90_high": "J90 95 % high (N·s)",
    "bracket_low_ns": "bracket low (N·s)", "bracket_high_ns": "bracket high (N·s)",
    "extrapolated_50": "J50 extrapolated", "extrapolated_90": "J90 extrapolated",
    "omega_rad_s": "yaw rate (rad/s)", "duration_s": "duration (s)",
    "commanded_rotation_deg": "commanded rotation (deg)",
    "angle_error_deg_mean_abs": "|angular error| mean (deg)", "angle_error_deg_std": "|angular error| std (deg)",
    "angle_error_deg_bias": "angular bias (deg)", "drift_m_mean": "drift mean (m)", "drift_m_std": "drift std (m)",
    "commanded_m_s": "commanded velocity (m/s)", "distance_m_mean": "distance mean (m)",
    "distance_m_std": "distance std (m)", "velocity_m_s_mean": "velocity mean (m/s)",
    "velocity_m_s_std": "velocity std (m/s)", "ratio_to_commanded": "ratio to commanded",
    "commanded_distance_m": "commanded distance (m)", "velocity_x_m_s": "vx (m/s)", "velocity_y_m_s": "vy (m/s)",
    "work_definition": "work definition", "positive_work_j_mean": "positive work mean (J)",
    "positive_work_j_std": "positive work std (J)", "energy_j_per_m_mean": "energy mean (J/m)",
    "energy_j_per_m_std": "energy std (J/m)", "robot_mass_kg": "robot mass (kg)",
    "cost_of_transport_mean": "cost of transport mean", "cost_of_transport_std": "cost of transport std",
    "metric": "metric", "condition": "condition", "controller_a": "controller A", "controller_b": "controller B",
    "source_a": "source A", "source_b": "source B", "n_a": "n A", "n_b": "n B", "value_a": "value A",
    "value_b": "value B", "difference": "difference", "statistic_name": "statistic",
    "statistic": "statistic value", "p_value": "p", "p_value_holm": "p (Holm)", "test": "test", "note": "note",
    "hardware": "hardware", "sim": "simulation", "relative_difference": "relative difference",
    "n_hardware": "n hardware", "n_sim": "n simulation", "significant": "significant (Holm)",
    "exceeds_threshold": "beyond threshold", "flagged": "flagged",
}
#: Headers of columns whose meaning depends on the table (``ci_low`` of a tolerance is in N·s).
TOLERANCE_HEADERS = {"ci_low": "J50 95 % low (N·s)", "ci_high": "J50 95 % high (N·s)"}
#: Unit suffixes of column names, for a column that has no entry in :data:`HEADERS`.
_UNITS = [("_j_per_m", "J/m"), ("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_ns", "N·s"), ("_ms", "ms"),
          ("_deg", "deg"), ("_kg", "kg"), ("_j", "J"), ("_n", "N"), ("_m", "m"), ("_s", "s"), ("_w", "W")]


def column_label(name: str, overrides: dict[str, str] | None = None) -> str:
    """The header of column ``name``: "impulse (N·s)", "velocity mean (m/s)", "energy mean (J/m)".

    Known columns come from :data:`HEADERS` (or ``overrides``); any other name is read as
    words plus a unit suffix (``peak_power_w_mean`` -> "peak power mean (W)").
    """
    if overrides and name in overrides:
        return overrides[name]
    if name in HEADERS:
        return HEADERS[name]
    stem, stat = name, ""
    for suffix in ("_mean", "_std", "_median"):
        if stem.endswith(suffix):
            stem, stat = stem[: -len(suffix)], " " + suffix[1:]
            break
    for suffix, unit in _UNITS:
        if stem.endswith(suffix) and len(stem) > len(suffix):
            return f"{stem[: -len(suffix)].replace('_', ' ')}{stat} ({unit})"
    return (stem + stat).replace("_", " ")


def column_labels(names: list[str], overrides: dict[str, str] | None = None) -> list[tuple[str, str]]:
    """(column, header) pairs for :func:`html_table`, headers from :func:`column_label`."""
    return [(n, column_label(n, overrides)) for n in names]


_MISSING_KEY = ((2, ""),)


def _missing(value) -> bool:
    return value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value))


def natural_key(value) -> tuple:
    """Sort key that orders numbers inside text by value: "79 N" before "214 N", "-x" after "+x".

    Numbers (int or float) sort by value; text is split into runs of digits (compared as
    numbers) and of other characters; missing values sort last.
    """
    if _missing(value):
        return _MISSING_KEY
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return ((0, float(value)),)
    return tuple((0, float(part)) if part[0].isdigit() else (1, part)
                 for part in _NUMBER_RUNS.findall(str(value)))


def sort_rows(table: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    """``table`` sorted by ``columns`` (those present) with :func:`natural_key`; stable."""
    cols = [c for c in columns if c in table.columns]
    if not cols or len(table) < 2:
        return table
    try:
        # each column's distinct values ranked by natural_key once, then one stable lexsort of the ranks
        ranks = [_natural_ranks(table[c].to_numpy(dtype=object)) for c in cols]
    except TypeError:  # an unhashable value: key every cell
        keys = [tuple(natural_key(v) for v in row) for row in table[cols].itertuples(index=False)]
        return table.iloc[sorted(range(len(table)), key=keys.__getitem__)]
    return table.iloc[np.lexsort(ranks[::-1])]


def _natural_ranks(values: np.ndarray) -> np.ndarray:
    """The rank of each value in :func:`natural_key` order (equal keys share a rank)."""
    memo: dict = {}
    cells = []
    for v in values:
        if _missing(v):
            cells.append(_MISSING_KEY)
            continue
        k = memo.get((type(v), v))  # keyed by type too: True == 1 but they sort apart
        if k is None:
            k = memo[(type(v), v)] = natural_key(v)
        cells.append(k)
    rank = {k: r for r, k in enumerate(sorted(set(cells)))}
    return np.fromiter((rank[k] for k in cells), dtype=np.int64, count=len(cells))


def html_table(table: pd.DataFrame, columns: list[tuple[str, str]], p_columns=("p_value", "p_value_holm"),
               max_rows: int | None = None, sort_by: list[str] | None = None) -> dict:
    """A table for the template: header labels and formatted rows (``columns``: (col, label)).

    ``sort_by`` sorts the rows with :func:`natural_key` first (numbers in text by value).
    """
    cols = [(c, label) for c, label in columns if c in table.columns]
    if sort_by:
        table = sort_rows(table, sort_by)
    shown = table if max_rows is None else table.head(max_rows)
    rows = []
    for rec in shown[[c for c, _ in cols]].itertuples(index=False):
        rows.append([fmt_p(v) if c in p_columns else fmt(v) for (c, _), v in zip(cols, rec)])
    return {"header": [label for _, label in cols], "rows": rows, "total": len(table),
            "truncated": max_rows is not None and len(table) > max_rows}


def breakable(text) -> "markupsafe.Markup":
    """``text`` escaped, with a line-break opportunity after each ``_`` and ``/`` (names such as
    ``single_contact_pp`` wrap at their separators, never inside a word or a number)."""
    import markupsafe

    escaped = str(markupsafe.escape(str(text)))
    return markupsafe.Markup(escaped.replace("_", "_<wbr>").replace("/", "/<wbr>"))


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
    env.filters["breakable"] = breakable
    try:
        template = env.get_template(TEMPLATE)
    except jinja2.TemplateNotFound as exc:
        raise SawbenchError(f"report template {TEMPLATE!r} not found; searched: {', '.join(search) or 'nothing'}") from exc
    return template.render(**context)
