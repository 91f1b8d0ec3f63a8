"""How a verdict row reads: metric names, the effect with its interval, the p-values.

Shared by report.html (:mod:`sawbench.report.build`) and the terminal table
(:mod:`sawbench.report.render.terminal`), so both show the same text. Rows may come straight
from the verdict computation (floats, NaN, inf) or from ``summary.json`` (null and the
strings ``"inf"`` / ``"-inf"``); both read the same.

:func:`headline` is what report.html shows first: one line per decisive finding (a row
whose ``better`` is not null), strongest evidence first (smallest Holm-adjusted p), then
one line for the rows without a detectable difference and one for those that could not be
compared. The table below it keeps the rows in metric order (:func:`sorted_rows`), the
order of ``summary.json``, the terminal table and the trade-off panels, so a metric is
found in the same place everywhere.
"""
from __future__ import annotations

import math

from sawbench.report.render.html import fmt, fmt_p
from sawbench.report.verdict.reasons import split_notes

#: Display name of each verdict metric, in the order the verdict lists them.
METRIC_LABELS = {
    "push_impulse_tolerance": "impulse tolerance (J50)",
    "push_success": "push success",
    "rotation_abs_error_deg": "rotation |angular error|",
    "rotation_drift_m": "rotation drift",
    "velocity_m_s": "velocity",
    "energy_j_per_m": "energy per metre",
    "cost_of_transport": "cost of transport",
}

NO_VERDICT = ("No verdict: it needs two controllers, or one controller in simulation and on hardware, "
              "measured on the same test.")
VERDICT_NOTE = ("One row per metric, group and pair of sides (two controllers within one source, or one "
                "controller's hardware against its simulation). The effect is a minus b (a ratio a / b for "
                "impulse tolerance; for velocity the difference in distance from the command) with its 95 % "
                "interval; Holm p is adjusted over the headline tests, one per row, separately for controller "
                "pairs and for hardware against simulation; a side is named better only when the interval "
                "excludes no difference.")


def number(value) -> float:
    """A verdict value as a float: None and null become NaN, "inf"/"-inf" infinity."""
    if value is None:
        return math.nan
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("inf", "+inf", "infinity"):
            return math.inf
        if text in ("-inf", "-infinity"):
            return -math.inf
        try:
            return float(text)
        except ValueError:
            return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def metric_label(metric: str) -> str:
    """The display name of a verdict metric (the metric id itself when unknown)."""
    return METRIC_LABELS.get(metric, str(metric).replace("_", " "))


def metric_order(metric: str) -> int:
    """Sort key: the verdict's metrics in the order of ``METRIC_LABELS``, unknown ones last."""
    keys = list(METRIC_LABELS)
    return keys.index(metric) if metric in keys else len(keys)


def _with_unit(value, unit: str | None) -> str:
    text = fmt(number(value))
    return text if text == "–" or not unit else f"{text} {unit}"


def value_text(row: dict, side: str) -> str:
    """``value_a`` or ``value_b`` of a row with its unit, e.g. "62 N·s"."""
    return _with_unit(row.get(f"value_{side}"), row.get("unit"))


def interval_text(row: dict) -> str:
    """The 95 % interval, e.g. "1.6–2.0" for a ratio, "-0.04 to 0.02" for a difference; "–" when undefined."""
    lo, hi = number(row.get("ci_low")), number(row.get("ci_high"))
    if math.isnan(lo) and math.isnan(hi):
        return "–"
    sep = "–" if row.get("effect") == "ratio" else " to "
    return f"{fmt(lo)}{sep}{fmt(hi)}"


def effect_text(row: dict, compact: bool = False) -> str:
    """The effect with its interval.

    "ratio 1.82× (95 % CI 1.6–2)" or "difference -0.01 m/s (95 % CI -0.04 to 0.02)"; with
    ``compact`` (a column headed "effect (95 % CI)") "1.82× (1.6–2)", "-0.01 m/s (-0.04 to 0.02)".
    """
    est = number(row.get("estimate"))
    ci = interval_text(row)
    if row.get("effect") == "ratio":
        head = ("" if compact else "ratio ") + (fmt(est) + "×" if not math.isnan(est) else "–")
    else:
        head = ("" if compact else "difference ") + _with_unit(est, row.get("unit"))
    if ci == "–":
        return head
    return f"{head} ({ci})" if compact else f"{head} (95 % CI {ci})"


def p_text(value) -> str:
    """A p-value as the report prints it ("< 0.001", "0.0123", "–")."""
    return fmt_p(number(value))


def sides_text(row: dict) -> str:
    """The two sides compared, "a vs b"."""
    return f"{row.get('a')} vs {row.get('b')}"


def reason_text(row: dict) -> str:
    """The row's ``reason`` with repeated parts ("x; y; x") said once; "" when there is none."""
    return "; ".join(dict.fromkeys(split_notes(row.get("reason"))))


def sorted_rows(rows) -> list[dict]:
    """Verdict rows in display order: by metric (``METRIC_LABELS`` order), keeping the given order within one."""
    rows = list(rows or [])
    return sorted(rows, key=lambda r: metric_order(r.get("metric")))


def display_rows(rows) -> list[dict]:
    """Verdict rows as report.html shows them: every cell a formatted string.

    Keys: ``anchor`` (the row's HTML id, :func:`row_anchor`), ``metric`` (display name), ``group``, ``a``, ``b``, ``value_a``, ``value_b`` (with
    unit), ``effect`` (with its interval), ``test``, ``p`` and ``p_holm``, ``better`` (label
    or ""), ``statement`` and ``reason`` ("" when there is none, or the statement already says it).
    """
    out = []
    for i, row in enumerate(sorted_rows(rows)):
        statement, reason = str(row.get("statement") or ""), reason_text(row)
        out.append({
            "anchor": row_anchor(i),
            "metric": metric_label(row.get("metric")), "metric_id": str(row.get("metric")),
            "group": str(row.get("group") or ""), "a": str(row.get("a")), "b": str(row.get("b")),
            "value_a": value_text(row, "a"), "value_b": value_text(row, "b"), "effect": effect_text(row),
            "test": str(row.get("test") or "–"), "p": p_text(row.get("p_value")),
            "p_holm": p_text(row.get("p_value_holm")), "better": str(row.get("better") or ""),
            "statement": statement, "reason": "" if reason in statement else reason,
        })
    return out


# -- the headline ----------------------------------------------------------------------------

#: Decisive findings the headline lists before pointing to the table for the rest.
HEADLINE_MAX = 8
#: Holm-adjusted p at or above which a finding is marked as not significant after adjustment.
ALPHA = 0.05


def row_anchor(index: int) -> str:
    """The HTML id of the verdict table's row ``index`` (in :func:`sorted_rows` order)."""
    return f"verdict-{index}"


def statement_head(statement: str) -> str:
    """A statement without its closing parenthesis of numbers.

    "quick walks closer to the 1 m/s command than base (1.00 vs 0.958 m/s; ...)" ->
    "quick walks closer to the 1 m/s command than base"; side labels in parentheses
    ("clock (sim)") stay, only the last balanced group at the end is cut.
    """
    text = str(statement or "").rstrip()
    if not text.endswith(")"):
        return text
    depth = 0
    for i in range(len(text) - 1, -1, -1):
        depth += (text[i] == ")") - (text[i] == "(")
        if depth == 0:
            return text[:i].rstrip() if i > 0 else text
    return text


def _short(value: float) -> str:
    """Two significant digits, whole numbers from 100 on ("0.042", "23", "172")."""
    if not math.isfinite(value):
        return fmt(value)
    if abs(value) >= 100:
        return f"{value:.0f}"
    text = f"{value:.2g}"
    return text if "e" not in text else fmt(value)


def _evidence_key(row: dict) -> tuple:
    holm, p = number(row.get("p_value_holm")), number(row.get("p_value"))
    return (holm if not math.isnan(holm) else math.inf, p if not math.isnan(p) else math.inf,
            metric_order(row.get("metric")))


def finding_detail(row: dict) -> str:
    """How much better the better side is, with the 95 % interval, oriented to the better side.

    Ratio rows (the statement already gives the ratio): "95 % CI 1.6–2.0". Difference rows:
    "by 23 J/m (95 % CI 17 to 28)"; push success "by 0.12 in success rate (95 % CI ...)".
    """
    est, lo, hi = number(row.get("estimate")), number(row.get("ci_low")), number(row.get("ci_high"))
    if row.get("effect") == "ratio":
        if row.get("better") == row.get("b") and row.get("better") != row.get("a"):
            lo, hi = (1.0 / hi if hi else math.inf), (1.0 / lo if lo else math.inf)
        return f"95 % CI {_short(lo)}–{_short(hi)}"
    lo, hi = sorted((abs(lo), abs(hi)))  # a decisive interval lies on one side of 0
    unit = row.get("unit") or ""
    amount = _short(abs(est)) + (f" {unit}" if unit else "")
    if row.get("metric") == "push_success":
        amount += " in success rate"
    return f"by {amount} (95 % CI {_short(lo)} to {_short(hi)})"


def source_of(label) -> str:
    """The source of a side label: "clock (sim)" -> "sim"; "" when the label names none."""
    text = str(label or "")
    return text.rsplit(" (", 1)[1][:-1] if text.endswith(")") and " (" in text else ""


def finding(row: dict, anchor: str = "", where: str = "") -> dict:
    """One headline line: ``head`` (who is better at what), ``detail`` (by how much),
    ``holm`` ("Holm p = 0.005"), ``weak`` (Holm p >= 0.05), ``anchor`` (the table row) and
    ``where`` (the source both sides share, when the verdict holds more than one)."""
    head = statement_head(row.get("statement") or "")
    if not head:
        group = "" if row.get("group") in (None, "", "all") else f" ({row.get('group')})"
        head = f"{row.get('better')} is better in {metric_label(row.get('metric'))}{group}"
    holm = number(row.get("p_value_holm"))
    holm_text = "" if math.isnan(holm) else "Holm p " + ("< 0.001" if holm < 0.001 else f"= {p_text(holm)}")
    return {"head": head, "detail": finding_detail(row), "holm": holm_text,
            "weak": not math.isnan(holm) and holm >= ALPHA, "anchor": anchor, "where": where}


def _defined(row: dict) -> bool:
    return not (math.isnan(number(row.get("ci_low"))) or math.isnan(number(row.get("ci_high")))
                or math.isnan(number(row.get("estimate"))))


def _where(rows: list[dict]) -> str:
    """ "impulse tolerance (J50) +x, -y; push success; drift 1 s, 5 s": metrics with their groups."""
    groups: dict[str, list[str]] = {}
    for row in rows:
        names = groups.setdefault(str(row.get("metric")), [])
        group = str(row.get("group") or "")
        if group and group != "all" and group not in names:
            names.append(group)
    return "; ".join(metric_label(m) + (" " + ", ".join(g) if g else "")
                     for m, g in sorted(groups.items(), key=lambda kv: metric_order(kv[0])))


def _comparisons(n: int) -> str:
    return f"{n} comparison" + ("" if n == 1 else "s")


def headline(rows) -> dict:
    """What report.html shows first (see the module docstring).

    Returns ``findings`` (at most :data:`HEADLINE_MAX` dicts of :func:`finding`, smallest
    Holm p first, then smallest raw p, then metric order), ``more`` (decisive rows not
    listed), ``no_difference`` and ``undefined`` (one sentence each, "" when there is no
    such row), ``total`` (rows).
    """
    ordered = sorted_rows(rows)
    anchors = {id(r): row_anchor(i) for i, r in enumerate(ordered)}
    decisive = sorted((r for r in ordered if r.get("better")), key=_evidence_key)
    same = [r for r in ordered if not r.get("better") and _defined(r)]
    undefined = [r for r in ordered if not r.get("better") and not _defined(r)]
    no_difference = undefined_text = ""
    if same:
        count = f"{len(same)} other" if decisive else str(len(same))
        no_difference = (f"No detectable difference in {count} comparison{'' if len(same) == 1 else 's'}: "
                         f"{_where(same)}.")
    if undefined:
        undefined_text = f"{_comparisons(len(undefined)).capitalize()} could not be made (the table says why): " \
                         f"{_where(undefined)}."
    sources = {source_of(r.get(side)) for r in ordered for side in ("a", "b")}

    def where(row: dict) -> str:
        a, b = source_of(row.get("a")), source_of(row.get("b"))
        return a if len(sources) > 1 and a == b else ""

    return {"findings": [finding(r, anchors[id(r)], where(r)) for r in decisive[:HEADLINE_MAX]],
            "more": max(0, len(decisive) - HEADLINE_MAX), "no_difference": no_difference,
            "undefined": undefined_text, "total": len(ordered)}
