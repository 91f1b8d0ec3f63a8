"""How a verdict row reads: metric names, the effect with its interval, the p-values, the claim.

Shared by report.html (:mod:`sawbench.report.build`) and the terminal
(:mod:`sawbench.report.render.terminal`), so both show the same text. Rows may come
straight from the verdict computation (floats, NaN, inf) or from ``summary.json`` (null
and the strings ``"inf"`` / ``"-inf"``); both read the same. Metric names and order come
from the metric registry (:mod:`sawbench.report.metrics.registry`).

:func:`headline` is what report.html and the terminal show first: the findings (claims
that hold under Holm's family-wise control), strongest evidence first; then, below them
and never as findings, the suggestive rows (significant only before the adjustment); then
one line for the rows without a detectable difference and one for those that could not be
told. The table below keeps the rows in registry order (:func:`sorted_rows`), the order of
``summary.json`` and the trade-off panels, so a metric is found in the same place everywhere.
"""
from __future__ import annotations

import math

from sawbench.report.metrics import registry
from sawbench.report.render.html import fmt, fmt_p
from sawbench.report.verdict.reasons import split_notes
from sawbench.report.verdict.statements import side_value, statement

NO_VERDICT = ("No verdict: it needs two controllers, or one controller in simulation and on hardware, "
              "measured on the same test.")
VERDICT_NOTE = ("One row per metric, group and pair of sides (two controllers within one source, or one "
                "controller's hardware against its simulation), with n, the trials each side ran. Every effect is "
                "a minus b (a ratio a / b for impulse tolerance), in the same sign in every table. A row is a "
                "finding only when its Holm-adjusted p is below 0.05, over the family of one row per concept of "
                "its kind; its interval is stated at the level that decision was made at (the CI's percentage), "
                "so the interval and the claim agree. Rows significant only before the adjustment are "
                "suggestive, never findings. \"could detect\": the smallest effect this design detects with "
                "80 % power at that level.")
CLAIM_WORDS = {"finding": "finding", "suggestive": "suggestive", "no_difference": "no detectable difference",
               "cannot_tell": "cannot tell", "identical": "identical outcomes"}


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
    """The display name of a verdict metric (the registry's label)."""
    return registry.label(metric)


def metric_order(metric: str) -> int:
    """Sort key: the registry's order, unknown metrics last."""
    return registry.order(metric)


def _numbers(row: dict) -> dict:
    """The row with its numbers as floats (from summary.json's null / "inf" too), for the sentence helpers."""
    out = dict(row)
    for f in ("value_a", "value_b", "value_a_high", "value_b_high", "estimate", "ci_low", "ci_high", "ci_level",
              "p_value", "p_value_holm", "detectable", "speed_a_m_s", "speed_b_m_s", "command_m_s"):
        out[f] = number(row.get(f))
    return out


def value_text(row: dict, side: str) -> str:
    """``value_a`` or ``value_b`` of a row with its unit and bound, e.g. "62 N·s", "more than 107 N·s"."""
    r = _numbers(row)
    if math.isnan(r[f"value_{side}"]):
        return "–"
    unit = row.get("unit")
    if row.get(f"bound_{side}"):
        text = side_value(r, side)
    else:
        text = fmt(r[f"value_{side}"])
    return f"{text} {unit}" if unit else text


def level_text(row: dict) -> str:
    """The interval's level, "99.6 %" (95 % where a row states none)."""
    level = number(row.get("ci_level"))
    level = 0.95 if math.isnan(level) else level
    return f"{100 * level:.3g} %"


def interval_text(row: dict) -> str:
    """The interval, e.g. "1.6–2.0" for a ratio, "-0.04 to 0.02" for a difference, "≥ 1.6" for a bound; "–" when undefined."""
    lo, hi = number(row.get("ci_low")), number(row.get("ci_high"))
    if math.isnan(lo) and math.isnan(hi):
        return "–"
    if row.get("effect") == "ratio":
        if lo <= 0 and math.isinf(hi):
            return "unbounded"
        if row.get("effect_bound") == "at_least" or math.isinf(hi):
            return f"≥ {fmt(lo)}"
        if row.get("effect_bound") == "at_most" or lo == 0:
            return f"≤ {fmt(hi)}"
        return f"{fmt(lo)}–{fmt(hi)}"
    if math.isinf(lo) and math.isinf(hi):
        return "unbounded"
    return f"{fmt(lo)} to {fmt(hi)}"


def effect_text(row: dict, compact: bool = False) -> str:
    """The effect with its interval and level.

    "ratio 1.82× (99.6 % CI 1.6–2)", "difference -0.01 m/s (95 % CI -0.04 to 0.02)", a bound
    "ratio ≥ 2.5× (one-sided)"; with ``compact`` (a column headed "effect (CI)") "1.82× (1.6–2, 99.6 %)".
    """
    est = number(row.get("estimate"))
    ci, level = interval_text(row), level_text(row)
    if ci == "unbounded":
        return ("" if compact else ("ratio " if row.get("effect") == "ratio" else "difference ")) + "unbounded"
    if row.get("effect") == "ratio":
        if math.isnan(est) and ci.startswith(("≥", "≤")):
            head = ("" if compact else "ratio ") + ci + "×"
            return f"{head} ({level}, one-sided)" if compact else f"{head} (one-sided {level} bound)"
        if math.isnan(est) and ci != "–":  # a bracketed side: the ratio is a range, with no point in it
            return f"{ci}× ({level})" if compact else f"ratio between {ci.replace('–', '× and ')}× ({level} CI)"
        head = ("" if compact else "ratio ") + (fmt(est) + "×" if not math.isnan(est) else "–")
    else:
        unit = row.get("unit")
        text = fmt(est)
        head = ("" if compact else "difference ") + (f"{text} {unit}" if unit and text != "–" else text)
    if ci == "–":
        return head
    return f"{head} ({ci}, {level})" if compact else f"{head} ({level} CI {ci})"


def p_text(value) -> str:
    """A p-value as the report prints it ("< 0.001", "0.0123", "–")."""
    return fmt_p(number(value))


def sides_text(row: dict) -> str:
    """The two sides compared, "a vs b"."""
    return f"{row.get('a')} vs {row.get('b')}"


def n_text(row: dict) -> str:
    """The trials of each side, "n = 5 vs 5"."""
    a, b = row.get("n_a"), row.get("n_b")
    return f"n = {a if a is not None else '–'} vs {b if b is not None else '–'}"


def reason_text(row: dict) -> str:
    """The row's ``reason`` with repeated parts ("x; y; x") said once; "" when there is none."""
    return "; ".join(dict.fromkeys(split_notes(row.get("reason"))))


def sorted_rows(rows) -> list[dict]:
    """Verdict rows in display order: by metric (registry order), keeping the given order within one."""
    rows = list(rows or [])
    return sorted(rows, key=lambda r: metric_order(r.get("metric")))


def row_anchor(index: int) -> str:
    """The HTML id of the verdict table's row ``index`` (in :func:`sorted_rows` order)."""
    return f"verdict-{index}"


def display_rows(rows) -> list[dict]:
    """Verdict rows as report.html shows them: every cell a formatted string.

    Keys: ``anchor``, ``metric`` (display name), ``metric_id``, ``group``, ``a``, ``b``, ``value_a``,
    ``value_b`` (with unit or bound), ``n``, ``effect`` (with its interval and level), ``test``,
    ``p`` and ``p_holm``, ``claim`` (its words) and ``claim_id``, ``better`` (label or ""),
    ``statement`` and ``reason`` ("" when there is none, or the statement already says it).
    """
    out = []
    for i, row in enumerate(sorted_rows(rows)):
        text, reason = str(row.get("statement") or ""), reason_text(row)
        claim = str(row.get("claim") or "")
        out.append({
            "anchor": row_anchor(i), "metric": metric_label(row.get("metric")), "metric_id": str(row.get("metric")),
            "group": str(row.get("group") or ""), "a": str(row.get("a")), "b": str(row.get("b")),
            "value_a": value_text(row, "a"), "value_b": value_text(row, "b"), "n": n_text(row),
            "effect": effect_text(row), "test": str(row.get("test") or "–"), "p": p_text(row.get("p_value")),
            "p_holm": p_text(row.get("p_value_holm")) if row.get("in_family") else "not in family",
            "claim": CLAIM_WORDS.get(claim, claim), "claim_id": claim, "better": str(row.get("better") or ""),
            "statement": text, "reason": "" if reason in text else reason,
        })
    return out


# -- the headline ----------------------------------------------------------------------------

#: Findings the headline lists before pointing to the table for the rest.
HEADLINE_MAX = 8


def statement_head(text: str) -> str:
    """A statement without its closing parenthesis of numbers.

    "quick has lower drift (5 s) than base (0.031 vs 0.052 m; ...)" ->
    "quick has lower drift (5 s) than base"; side labels and groups in parentheses stay,
    only the last balanced group at the end is cut.
    """
    text = str(text or "").rstrip()
    if not text.endswith(")"):
        return text
    depth = 0
    for i in range(len(text) - 1, -1, -1):
        depth += (text[i] == ")") - (text[i] == "(")
        if depth == 0:
            return text[:i].rstrip() if i > 0 else text
    return text


def _evidence_key(row: dict) -> tuple:
    holm, p = number(row.get("p_value_holm")), number(row.get("p_value"))
    return (holm if not math.isnan(holm) else math.inf, p if not math.isnan(p) else math.inf,
            metric_order(row.get("metric")))


def source_of(label) -> str:
    """The source of a side label: "clock (sim)" -> "sim"; "" when the label names none."""
    text = str(label or "")
    return text.rsplit(" (", 1)[1][:-1] if text.endswith(")") and " (" in text else ""


def finding(row: dict, anchor: str = "", where: str = "") -> dict:
    """One headline line: ``head`` (who is better at what), ``detail`` (the numbers in the statement's
    parenthesis), ``anchor`` (the table row), ``where`` (the source both sides share, when the verdict
    holds more than one) and ``n`` (the trials of each side)."""
    text = str(row.get("statement") or "") or statement(_numbers(row))
    text = text.removeprefix("suggestive only, not a finding: ")
    head = statement_head(text)
    detail = text[len(head):].strip()
    if detail.startswith("(") and detail.endswith(")"):
        detail = detail[1:-1]
    return {"head": head, "detail": detail, "anchor": anchor, "where": where, "n": n_text(row)}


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
    """What report.html and the terminal show first (see the module docstring).

    Returns ``findings`` (at most :data:`HEADLINE_MAX` dicts of :func:`finding`, smallest Holm p
    first), ``more`` (findings not listed), ``suggestive`` (dicts of :func:`finding` for the rows
    significant only before the adjustment), ``no_difference`` and ``untold`` (one sentence
    each, "" when there is no such row) and ``total`` (rows).
    """
    ordered = sorted_rows(rows)
    anchors = {id(r): row_anchor(i) for i, r in enumerate(ordered)}
    sources = {source_of(r.get(side)) for r in ordered for side in ("a", "b")}

    def where(row: dict) -> str:
        a, b = source_of(row.get("a")), source_of(row.get("b"))
        return a if len(sources) > 1 and a == b else ""

    findings = sorted((r for r in ordered if r.get("claim") == "finding"), key=_evidence_key)
    # only rows of the family: a descriptive row repeats a quantity the family holds (energy per metre
    # beside the cost of transport) and is in the table, not in the headline
    suggestive = sorted((r for r in ordered if r.get("claim") == "suggestive" and r.get("in_family", True)),
                        key=_evidence_key)
    same = [r for r in ordered if r.get("claim") == "no_difference"]
    untold = [r for r in ordered if r.get("claim") in ("cannot_tell", "identical")]
    no_difference = untold_text = ""
    if same:
        no_difference = (f"No detectable difference in {_comparisons(len(same))} (each row says what this design "
                         f"could have detected): {_where(same)}.")
    if untold:
        untold_text = (f"{_comparisons(len(untold)).capitalize()} could not be told apart or gave identical "
                       f"outcomes (the table says why): {_where(untold)}.")
    return {"findings": [finding(r, anchors[id(r)], where(r)) for r in findings[:HEADLINE_MAX]],
            "more": max(0, len(findings) - HEADLINE_MAX),
            "suggestive": [finding(r, anchors[id(r)], where(r)) for r in suggestive],
            "no_difference": no_difference, "untold": untold_text, "total": len(ordered)}


def title(rows, campaigns: list[dict]) -> str:
    """The report's title: the controllers compared ("base vs quick"), and "hardware against
    simulation" when it compares sources too; else the campaigns' controllers."""
    names: list[str] = []
    kinds = set()
    for r in sorted_rows(rows):
        kinds.add(r.get("kind"))
        for side in ("a", "b"):
            name = str(r.get(side)).rsplit(" (", 1)[0]
            if name not in names:
                names.append(name)
    if not names:
        names = sorted({c for h in campaigns for c in h.get("controllers", [])})
    text = "sawbench report: " + (" vs ".join(names) if names else "no controllers")
    if "sim_vs_hardware" in kinds:
        text += ", hardware against simulation" if "controllers" in kinds else ": hardware against simulation"
    return text
