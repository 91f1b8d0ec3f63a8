"""How a verdict row reads: metric names, the effect with its interval, the p-values.

Shared by report.html (:mod:`sawbench.report.build`) and the terminal table
(:mod:`sawbench.report.terminal`), so both show the same text. Rows may come straight
from the verdict computation (floats, NaN, inf) or from ``summary.json`` (null and the
strings ``"inf"`` / ``"-inf"``); both read the same.
"""
from __future__ import annotations

import math

from sawbench.report.html import fmt, fmt_p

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
    parts, depth, current = [], 0, ""
    for ch in str(row.get("reason") or ""):
        depth += (ch == "(") - (ch == ")")
        if ch == ";" and depth == 0:
            parts.append(current.strip())
            current = ""
        else:
            current += ch
    parts.append(current.strip())
    return "; ".join(dict.fromkeys(p for p in parts if p))


def sorted_rows(rows) -> list[dict]:
    """Verdict rows in display order: by metric (``METRIC_LABELS`` order), keeping the given order within one."""
    rows = list(rows or [])
    return sorted(rows, key=lambda r: metric_order(r.get("metric")))


def display_rows(rows) -> list[dict]:
    """Verdict rows as report.html shows them: every cell a formatted string.

    Keys: ``metric`` (display name), ``group``, ``a``, ``b``, ``value_a``, ``value_b`` (with
    unit), ``effect`` (with its interval), ``test``, ``p`` and ``p_holm``, ``better`` (label
    or ""), ``statement`` and ``reason`` ("" when there is none, or the statement already says it).
    """
    out = []
    for row in sorted_rows(rows):
        statement, reason = str(row.get("statement") or ""), reason_text(row)
        out.append({
            "metric": metric_label(row.get("metric")), "metric_id": str(row.get("metric")),
            "group": str(row.get("group") or ""), "a": str(row.get("a")), "b": str(row.get("b")),
            "value_a": value_text(row, "a"), "value_b": value_text(row, "b"), "effect": effect_text(row),
            "test": str(row.get("test") or "–"), "p": p_text(row.get("p_value")),
            "p_holm": p_text(row.get("p_value_holm")), "better": str(row.get("better") or ""),
            "statement": statement, "reason": "" if reason in statement else reason,
        })
    return out
