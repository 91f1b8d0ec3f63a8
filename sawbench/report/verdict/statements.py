"""One English sentence per verdict row, said as strongly as its claim allows and no more.

- a **finding**: who is better, by how much, with the interval at the row's level and
  Holm's p ("quick has lower drift (5 s) than base (0.031 vs 0.052 m; 0.021 m lower,
  99.6 % CI 0.004 to 0.038; Holm p = 0.01)"); a J50 that is a bound reads as one
  ("withstands at least 2.5x the forward (+x) impulse of b (J50 more than 107 vs 42.4 N·s ...)");
- **suggestive**: the same comparison marked "suggestive only", with the reason it is not a
  finding (its Holm-adjusted p, or that it is outside the family);
- **no detectable difference**: both values, the effect with its interval, and the smallest
  effect the design could have detected ("could detect 0.05 m/s or more");
- **cannot tell** / **identical outcomes**: why no comparison was possible.

Energy rows whose walks differ in speed by more than ``SPEED_NOTE_FRACTION`` say so next to
the claim (energy per metre depends on speed).
"""
from __future__ import annotations

import math

from sawbench.report.metrics.registry import MetricId
from sawbench.report.metrics.registry import metric as registered
from sawbench.trials.trial import TestName

DIRECTION_WORDS = {"+x": "forward (+x)", "-x": "backward (-x)", "+y": "sideways (+y)", "-y": "sideways (-y)"}
SPEED_NOTE_FRACTION = 0.02


def _g(v: float, digits: int = 3) -> str:
    """A number with ``digits`` significant digits, trailing zeros kept (1.00, 62.0, 0.100)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "undefined"
    if math.isinf(v):
        return "∞" if v > 0 else "-∞"
    if v != 0 and abs(v) >= 10 ** digits:
        return f"{v:.0f}"
    text = f"{v:#.{digits}g}"
    return text.rstrip(".") if "e" not in text else f"{v:.{digits}g}"


def p_words(p: float, name: str = "p") -> str:
    """ "p = 0.012", "p < 0.001", "p undefined"."""
    if p is None or math.isnan(p):
        return f"{name} undefined"
    return f"{name} < 0.001" if p < 0.001 else f"{name} = {p:.2g}"


def level_words(level: float, one_sided: bool = False) -> str:
    """ "99.6 % CI", or "one-sided 99.8 % bound" (the end of a two-sided interval at ``level``)."""
    if one_sided:
        return f"one-sided {_pct(1 - (1 - level) / 2)} % bound"
    return f"{_pct(level)} % CI"


def _pct(level: float) -> str:
    text = f"{100 * level:.3g}"
    return text


def _name(label: str, row: dict) -> str:
    """A side's name: the controller alone when both sides share the source."""
    return str(label).rsplit(" (", 1)[0] if row.get("kind") == "controllers" else str(label)


def what(row: dict) -> str:
    """The metric and group of a row as a phrase ("|angular error| (5 s)", "forward (+x) impulse tolerance")."""
    m = registered(row["metric"])
    if m.effect == "ratio":
        return f"{DIRECTION_WORDS.get(row['group'], row['group'])} impulse tolerance"
    return m.name + ("" if row.get("group") in (None, "", "all") else f" ({row['group']})")


def side_value(row: dict, side: str) -> str:
    """A side's value, as a bound where it is one ("more than 107", "between 40 and 45")."""
    bound, v, high = row.get(f"bound_{side}"), row.get(f"value_{side}"), row.get(f"value_{side}_high")
    if bound == "more_than":
        return f"more than {_g(v)}"
    if bound == "less_than":
        return f"less than {_g(v)}"
    if bound == "between":
        return f"about {_g(v)}" if v == high else f"between {_g(v)} and {_g(high)}"
    return _g(v)


def _orient(row: dict) -> tuple[bool, str, str]:
    """(a is the better side?, better label, worse label); for a non-finding, the side the estimate favours."""
    if row.get("better"):
        a_first = row["better"] == row["a"]
    else:
        m = registered(row["metric"])
        null = 1.0 if m.effect == "ratio" else 0.0
        est = row["estimate"]
        if est is None or math.isnan(est):
            est = _interval_centre(row, null)
        a_higher = est > null
        a_first = (not a_higher) if m.lower_is_better else a_higher
    return a_first, (row["a"] if a_first else row["b"]), (row["b"] if a_first else row["a"])


def _interval_centre(row: dict, null: float) -> float:
    """Where a row without a point estimate leans: the middle of its interval (geometric for a ratio)."""
    lo, hi = row.get("ci_low"), row.get("ci_high")
    if lo is None or hi is None or math.isnan(lo) or math.isnan(hi):
        return null
    if null == 1.0:
        if math.isinf(hi):
            return math.inf if lo > 0 else null
        if lo <= 0:
            return 0.0
        return math.sqrt(lo * hi)
    return (lo + hi) / 2.0 if math.isfinite(lo) and math.isfinite(hi) else null


def _interval(row: dict, a_first: bool, oriented: bool = True) -> str:
    """The effect's interval ("1.20-1.52x", "0.004 to 0.038 m"): of a - b (a / b), or with ``oriented``
    as the amount the first-named side is better by (``a_first``: a is named first)."""
    lo, hi, m = row["ci_low"], row["ci_high"], registered(row["metric"])
    if lo is None or hi is None or math.isnan(lo) or math.isnan(hi):
        return "no interval"
    if m.effect == "ratio":
        if lo <= 0 and math.isinf(hi):
            return "unbounded"
        if oriented and not a_first:
            lo, hi = (1.0 / hi if hi else math.inf), (1.0 / lo if lo else math.inf)
        return f"{_g(lo)}-{_g(hi)}x"
    if math.isinf(lo) and math.isinf(hi):
        return "unbounded"
    sign = (1.0 if a_first != m.lower_is_better else -1.0) if oriented else 1.0
    lo, hi = sorted((sign * lo, sign * hi))
    unit = f" {m.unit}" if m.unit else ""
    return f"{_g(lo, 2)} to {_g(hi, 2)}{unit}"


def _ratio_claim(row: dict, a_first: bool) -> str:
    """ "withstands 1.3x", "withstands at least 2.5x", "withstands 1.2x to 1.6x" (oriented)."""
    bound = row.get("effect_bound")
    lo, hi, est = row["ci_low"], row["ci_high"], row["estimate"]
    if not a_first:
        lo, hi = (1.0 / hi if hi else math.inf), (1.0 / lo if lo else math.inf)
        est = 1.0 / est if est else math.nan
        bound = {"at_least": "at_most", "at_most": "at_least"}.get(bound, bound)
    if bound == "at_least":
        return f"at least {_g(lo)}x"
    if bound == "between":
        return "a ratio these trials do not bound" if lo <= 0 and math.isinf(hi) else f"{_g(lo)}x to {_g(hi)}x"
    if bound == "at_most":
        return f"at most {_g(hi)}x"
    return f"{_g(est)}x"


def _speed_note(row: dict) -> str:
    sa, sb = row.get("speed_a_m_s"), row.get("speed_b_m_s")
    if registered(row["metric"]).test != TestName.ENERGY or sa is None or sb is None or math.isnan(sa) \
            or math.isnan(sb) or max(abs(sa), abs(sb)) == 0:
        return ""
    gap = abs(sa - sb) / max(abs(sa), abs(sb))
    if gap <= SPEED_NOTE_FRACTION:
        return ""
    return (f"; note: the walks differ in speed, {_name(row['a'], row)} {_g(sa)} vs {_name(row['b'], row)} "
            f"{_g(sb)} m/s ({100 * gap:.0f} % apart), and energy per metre depends on speed")


def _comparison(row: dict) -> tuple[str, str]:
    """(the claim clause, its numbers) of a finding or a suggestive row."""
    m = registered(row["metric"])
    a_first, win, lose = _orient(row)
    wn, ln = _name(win, row), _name(lose, row)
    one_sided = row.get("effect_bound") in ("at_least", "at_most")
    level = level_words(row["ci_level"], one_sided)
    sv = (side_value(row, "a"), side_value(row, "b"))
    vw, vl = sv if a_first else sv[::-1]
    unit = f" {m.unit}" if m.unit else ""
    if m.effect == "ratio":
        where = DIRECTION_WORDS.get(row["group"], row["group"])
        clause = f"{wn} withstands {_ratio_claim(row, a_first)} the {where} impulse of {ln}"
        numbers = f"J50 {vw} vs {vl} N·s; " + (level if one_sided else f"{level} {_interval(row, a_first)}")
        return clause, numbers
    amount = abs(row["estimate"])
    more = "lower" if m.lower_is_better else "higher"
    clause = f"{wn} {m.phrase.format(name=what(row))} {ln}"
    if m.id == MetricId.VELOCITY_ABS_ERROR:
        speeds = (row.get("speed_a_m_s"), row.get("speed_b_m_s"))
        sw, sl = speeds if a_first else speeds[::-1]
        numbers = (f"mean |error| {_g(float(vw))} vs {_g(float(vl))} m/s at {_g(sw)} vs {_g(sl)} m/s; "
                   f"{_g(amount, 2)} m/s closer, {level} {_interval(row, a_first)}")
    elif m.id == MetricId.PUSH_SUCCESS:
        numbers = (f"success {vw} vs {vl} over the conditions both ran; {_g(amount, 2)} higher, "
                   f"{level} {_interval(row, a_first)}")
    else:
        numbers = f"{m.centre} {vw} vs {vl}{unit}; {_g(amount, 2)}{unit} {more}, {level} {_interval(row, a_first)}"
    return clause, numbers + _speed_note(row)


def _detectable(row: dict) -> str:
    m, d = registered(row["metric"]), row.get("detectable")
    if d is None or math.isnan(d):
        return ""
    if math.isinf(d):
        return f"no effect is detectable at this level with {row['n_a']} and {row['n_b']} trials"
    if m.effect == "ratio":
        return f"could detect a ratio of {_g(d, 2)}x or more"
    unit = f" {m.unit}" if m.unit else ""
    return f"could detect {_g(d, 2)}{unit} or more"


def _plain(reason) -> str:
    text = str(reason or "undefined")
    for prefix in ("cannot tell: ", "identical outcomes: "):
        text = text.replace(prefix, "")
    return text


def statement(row: dict) -> str:
    """The sentence of a verdict row (see the module docstring)."""
    claim = row["claim"]
    m = registered(row["metric"])
    if claim == "cannot_tell":
        return f"cannot tell {what(row)}: {_plain(row.get('reason'))}"
    if claim == "identical":
        detail = _plain(row.get("reason")) if row.get("reason") and "identical" in str(row.get("reason")) else \
            "both sides gave the same outcomes condition by condition"
        return f"identical outcomes in {what(row)}: {detail}"
    holm = p_words(row["p_value_holm"], "Holm p")
    if claim == "finding":
        clause, numbers = _comparison(row)
        return f"{clause} ({numbers}; {holm})"
    if claim == "suggestive":
        clause, numbers = _comparison(row)
        why = (f"{p_words(row['p_value'])}, but {holm}: not significant after Holm's adjustment"
               if row.get("in_family") else f"{p_words(row['p_value'])}; descriptive, outside the Holm family")
        return f"suggestive only, not a finding: {clause} ({numbers}; {why})"
    unit = f" {m.unit}" if m.unit else ""
    a_first = True
    if m.effect == "ratio":
        eff = f"ratio {_g(row['estimate'], 2)}" if not math.isnan(row["estimate"]) else _ratio_claim(row, True)
        numbers = f"J50 {side_value(row, 'a')} vs {side_value(row, 'b')} N·s; {eff}"
    else:
        numbers = (f"{m.centre} {side_value(row, 'a')} vs {side_value(row, 'b')}{unit}; difference "
                   f"{_g(row['estimate'], 2)}{unit}")
    ci = _interval(row, a_first, oriented=False)
    if not numbers.endswith("do not bound"):
        numbers += f", {level_words(row['ci_level'])} {ci}" if ci not in ("no interval", "unbounded") else f", {ci}"
    tail = "; ".join(filter(None, [_detectable(row), p_words(row["p_value"])]))
    return f"no detectable difference in {what(row)} ({numbers}; {tail}{_speed_note(row)})"


__all__ = ["DIRECTION_WORDS", "SPEED_NOTE_FRACTION", "level_words", "p_words", "side_value", "statement", "what"]
