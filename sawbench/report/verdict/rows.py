"""The verdict: which side is better on each metric, by how much, and how sure.

:func:`verdict_rows` compares, for every metric of the registry
(:mod:`sawbench.report.metrics.registry`) and group, every pair of controllers within one
source, and each controller's hardware trials against its simulated ones. Each row holds
both values and the number of trials of each side, the effect (a minus b, or the ratio a / b
for impulse tolerance) with its interval at the level the row's claim was decided at,
the test and its p-value, the Holm-adjusted p-value, the claim (:mod:`sawbench.report.verdict.claims`:
``finding``, ``suggestive``, ``no_difference``, ``cannot_tell``, ``identical``), the better
side (findings only), the smallest effect the design could detect, and one sentence
(:mod:`sawbench.report.verdict.statements`). The fields are ``VERDICT_FIELDS`` (the
``summary.json`` contract, docs/summary-json.md) followed by ``EXTRA_FIELDS``.

The analyses, by the registry's :class:`~sawbench.report.metrics.registry.Analysis`:

- impulse tolerance per direction: the J50 ratio from the push comparison model
  (:mod:`sawbench.report.verdict.pushmodel`), a bound where a side's J50 is one;
- push success over the push conditions both sides ran: the score test and interval;
- the continuous metrics per group: Welch's test and interval on the per-trial values
  (``continuous_test="mannwhitney"``: the Hodges-Lehmann shift and the Mann-Whitney test;
  values are then medians), and always so for the median |angular error|.

Infinite values stay float inf; undefined ones are NaN with ``reason``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
import pandas as pd

from sawbench.report.metrics import values as trial_values
from sawbench.report.metrics import registry
from sawbench.report.metrics.registry import Analysis, Family, Metric
from sawbench.report.stats import twogroup
from sawbench.report.stats.core import CONTINUOUS_TESTS
from sawbench.report.verdict import statements
from sawbench.report.verdict.claims import ALPHA, claim_of, holm_levels
from sawbench.report.verdict.pushmodel import push_model_comparisons
from sawbench.report.verdict.reasons import split_notes
from sawbench.trials.trial import TestName

VERDICT_FIELDS = ["metric", "group", "a", "b", "n_a", "n_b", "value_a", "value_b", "unit", "effect", "estimate",
                  "ci_low", "ci_high", "ci_level", "test", "p_value", "p_value_holm", "in_family", "claim", "better",
                  "detectable", "statement", "reason"]
#: Verdict fields that hold numbers: each is a number, "inf"/"-inf", or null with a ``reason``.
VERDICT_NUMBERS = ("value_a", "value_b", "estimate", "ci_low", "ci_high", "p_value", "p_value_holm")
EXTRA_FIELDS = ["kind", "method", "bound_a", "bound_b", "value_a_high", "value_b_high", "effect_bound",
                "command_m_s", "speed_a_m_s", "speed_b_m_s"]


def side_label(controller: str, source: str) -> str:
    """The label of one side: controller and source, e.g. "single_contact (sim)"."""
    return f"{controller} ({source})"


@dataclass
class Candidate:
    """One comparison before the claims are decided."""

    metric: Metric
    group: str
    kind: str
    a: tuple[str, str]
    b: tuple[str, str]
    result: twogroup.TwoGroup
    value_a: float
    value_b: float
    reason: str = ""
    extra: dict = field(default_factory=dict)
    in_family: bool = False


def _pairs(keys) -> list[tuple[str, tuple[str, str], tuple[str, str]]]:
    """(kind, (ctrl_a, src_a), (ctrl_b, src_b)) for every pair of sides among ``keys``."""
    sides = set(keys)
    out = []
    for src in sorted({s for _, s in sides}):
        ctrls = sorted(c for c, s in sides if s == src)
        out += [("controllers", (a, src), (b, src)) for a, b in combinations(ctrls, 2)]
    for ctrl in sorted({c for c, _ in sides}):
        if (ctrl, "hardware") in sides and (ctrl, "sim") in sides:
            out.append(("sim_vs_hardware", (ctrl, "hardware"), (ctrl, "sim")))
    return out


def _reason(*texts) -> str:
    parts = [p for t in texts if isinstance(t, str) for p in split_notes(t)]
    return "; ".join(dict.fromkeys(parts))


# -- the analyses ------------------------------------------------------------------------------------


def _push_model(metric: Metric, records: pd.DataFrame, continuous_test: str) -> list[Candidate]:
    out = []
    for kind, fixed, direction, a, b, comp in push_model_comparisons(records):
        sa, sb = ((a, fixed), (b, fixed)) if kind == "controllers" else ((fixed, a), (fixed, b))
        extra = {"bound_a": comp.a.bound, "bound_b": comp.b.bound, "value_a_high": comp.a.value_high,
                 "value_b_high": comp.b.value_high, "effect_bound": comp.effect_bound,
                 "method": "; ".join(filter(None, [comp.model, comp.result.method]))}
        out.append(Candidate(metric, direction, kind, sa, sb, comp.result, comp.a.value, comp.b.value,
                             _reason(comp.reason, comp.a.note, comp.b.note), extra))
    return out


def _success_rate(metric: Metric, records: pd.DataFrame, continuous_test: str) -> list[Candidate]:
    run = trial_values.push_trials(records)
    if run.empty:
        return []
    ok = (~run["fell"].astype(bool)).astype(int)
    counts = ok.groupby([run["controller"], run["source"], run["direction"], run["force_n"], run["duration_ms"]],
                        sort=True).agg(["sum", "size"])
    by_side: dict[tuple, dict] = {}
    for (ctrl, src, *cond), k, n in zip(counts.index, counts["sum"].tolist(), counts["size"].tolist()):
        by_side.setdefault((ctrl, src), {})[tuple(cond)] = (int(k), int(n))
    out = []
    for kind, a, b in _pairs(by_side):
        ga, gb = by_side[a], by_side[b]
        shared = [c for c in ga if c in gb]
        ka, na = sum(ga[c][0] for c in shared), sum(ga[c][1] for c in shared)
        kb, nb = sum(gb[c][0] for c in shared), sum(gb[c][1] for c in shared)
        if not shared:
            res = twogroup.untestable(twogroup.SCORE_TEST, twogroup.SCORE_METHOD, math.nan, 0, 0,
                                      "no push condition was run by both sides")
        else:
            res = twogroup.proportions(ka, na, kb, nb)
            if not res.identical and all(ga[c] == gb[c] for c in shared):
                res = twogroup.TwoGroup(**{**res.__dict__, "identical": True})
        out.append(Candidate(metric, "all", kind, a, b, res, ka / na if na else math.nan, kb / nb if nb else math.nan,
                             extra={"method": f"{res.method}; pooled over the {len(shared)} push conditions both "
                                              "sides ran"}))
    return out


def _continuous(metric: Metric, records: pd.DataFrame, continuous_test: str) -> list[Candidate]:
    kind = "mannwhitney" if metric.analysis is Analysis.MANN_WHITNEY else continuous_test
    samples = metric.values(records)
    if samples.empty:
        return []
    compare = twogroup.welch if kind == "welch" else twogroup.mann_whitney
    centre = np.mean if kind == "welch" else np.median
    out = []
    for group, grp in samples.groupby("group", sort=False):
        sides = {side: g for side, g in grp.groupby(["controller", "source"], sort=False)}
        for pair_kind, a, b in _pairs(sides):
            va, vb = sides[a]["value"].to_numpy(float), sides[b]["value"].to_numpy(float)
            res = compare(va, vb)
            extra = {"method": res.method}
            speeds = (sides[a]["speed_m_s"].to_numpy(float), sides[b]["speed_m_s"].to_numpy(float))
            if not (np.isnan(speeds[0]).all() or np.isnan(speeds[1]).all()):
                extra["speed_a_m_s"], extra["speed_b_m_s"] = float(np.nanmean(speeds[0])), float(np.nanmean(speeds[1]))
            command = sides[a]["command_m_s"].to_numpy(float)
            if command.size and not np.isnan(command[0]):
                extra["command_m_s"] = float(command[0])
            out.append(Candidate(metric, str(group), pair_kind, a, b, res, float(centre(va)) if va.size else math.nan,
                                 float(centre(vb)) if vb.size else math.nan, extra=extra))
    return out


ANALYSES = {Analysis.PUSH_MODEL: _push_model, Analysis.SUCCESS_RATE: _success_rate,
            Analysis.CONTINUOUS: _continuous, Analysis.MANN_WHITNEY: _continuous}


def candidates(records: pd.DataFrame, continuous_test: str = "welch") -> list[Candidate]:
    """Every comparison of every registered metric whose test the records hold."""
    tests = {str(t) for t in records["test"].dropna().unique()} if "test" in records else set()
    out = []
    for metric in registry.METRICS:
        wanted = {str(metric.test)} | ({TestName.VELOCITY.value} if metric.test == TestName.ENERGY else set())
        if tests & wanted:
            out += ANALYSES[metric.analysis](metric, records, continuous_test)
    return out


# -- the family and the claims ---------------------------------------------------------------------


def _family(cands: list[Candidate]) -> None:
    """Mark the rows in the Holm family: one row per concept (see the registry's docstring)."""
    with_mass = {(c.kind, c.group, c.a, c.b) for c in cands
                 if c.metric.family is Family.ENERGY_WITH_MASS and c.result.testable}
    for c in cands:
        fam = c.metric.family
        if fam is Family.HEADLINE or fam is Family.ENERGY_WITH_MASS:
            c.in_family = c.result.testable
        elif fam is Family.ENERGY_WITHOUT_MASS:
            c.in_family = c.result.testable and (c.kind, c.group, c.a, c.b) not in with_mass
            if (c.kind, c.group, c.a, c.b) in with_mass:
                c.reason = _reason(c.reason, "descriptive: the cost of transport of the same walks is in the "
                                             "Holm family (the same number over m g)")
        else:
            c.in_family = False
            c.reason = _reason(c.reason, "descriptive, outside the Holm family (the same trials as a metric in it)")


def _row(c: Candidate, p_holm: float, level: float) -> dict:
    res, m = c.result, c.metric
    claim = claim_of(res.testable, res.identical, c.in_family, res.p_value, p_holm)
    lo, hi = res.interval(level) if res.testable else (math.nan, math.nan)
    reason = c.reason
    if res.testable and math.isnan(lo) and math.isnan(hi):
        reason = _reason(reason, "no interval: the test accepts a single value (ties)")
    better = None
    if claim == "finding":
        null = 1.0 if m.effect == "ratio" else 0.0
        a_higher = True if lo > null else False if hi < null else bool(res.estimate > null)
        higher, lower = (c.a, c.b) if a_higher else (c.b, c.a)
        better = side_label(*(lower if m.lower_is_better else higher))
    row = {
        "metric": str(m.id), "group": c.group, "a": side_label(*c.a), "b": side_label(*c.b),
        "n_a": int(res.n_a), "n_b": int(res.n_b), "value_a": float(c.value_a), "value_b": float(c.value_b),
        "unit": m.unit, "effect": m.effect, "estimate": float(res.estimate), "ci_low": float(lo),
        "ci_high": float(hi), "ci_level": float(level), "test": res.test, "p_value": float(res.p_value),
        "p_value_holm": float(p_holm), "in_family": bool(c.in_family), "claim": claim, "better": better,
        "detectable": float(res.detectable(level)), "statement": "",
        "reason": _reason(res.reason, reason) or None, "kind": c.kind,
    }
    row.update({f: None for f in EXTRA_FIELDS if f not in row})
    row.update(c.extra)
    for f in ("value_a_high", "value_b_high", "command_m_s", "speed_a_m_s", "speed_b_m_s"):
        row[f] = math.nan if row[f] is None else float(row[f])
    return row


def decide(cands: list[Candidate], alpha: float = ALPHA) -> list[dict]:
    """The verdict rows of ``cands``: Holm per kind over the family, claims, levels, statements."""
    _family(cands)
    p_holm = [math.nan] * len(cands)
    levels = [1.0 - alpha] * len(cands)
    for kind in ("controllers", "sim_vs_hardware"):
        idx = [i for i, c in enumerate(cands) if c.kind == kind and c.in_family]
        adjusted, lv = holm_levels([cands[i].result.p_value for i in idx], alpha)
        for i, p, level in zip(idx, adjusted, lv):
            p_holm[i] = float(p)
            if not math.isnan(level):
                levels[i] = float(level)
    rows = [_row(c, p, level) for c, p, level in zip(cands, p_holm, levels)]
    for r in rows:
        r["statement"] = statements.statement(r)
    rows.sort(key=lambda r: (registry.order(r["metric"]), r["kind"] != "controllers"))
    return rows


def verdict_rows(records: pd.DataFrame, continuous_test: str = "welch", alpha: float = ALPHA) -> list[dict]:
    """The verdict for a records DataFrame (see the module docstring).

    ``continuous_test`` is "welch" (difference of means) or "mannwhitney" (Hodges-Lehmann
    shift, Mann-Whitney). Returns dicts with ``VERDICT_FIELDS`` then ``EXTRA_FIELDS``, in
    registry order, controller pairs before hardware against simulation.
    """
    if continuous_test not in CONTINUOUS_TESTS:
        raise ValueError(f"unknown continuous test {continuous_test!r}; available: {', '.join(CONTINUOUS_TESTS)}")
    return decide(candidates(records, continuous_test), alpha)


def why_no_verdict(records: pd.DataFrame) -> str:
    """Why the records give no verdict row, in one sentence naming the sides there are."""
    if "status" not in records or not (records["status"] == "done").any():
        return "No verdict: no trial has been run yet (every planned trial is pending)."
    run = records[records["status"] == "done"]
    src = run["source"].fillna("hardware") if "source" in run else pd.Series("hardware", index=run.index)
    sides = sorted(set(zip(run["controller"].astype(str), src.astype(str))))
    if len(sides) == 1:
        c, s = sides[0]
        return (f"No verdict: only {c} ({s}) has run trials; a verdict needs two controllers in one source, or "
                "one controller on hardware and in simulation.")
    tests = {side: sorted(set(run.loc[(run["controller"].astype(str) == side[0]) & (src.astype(str) == side[1]),
                                      "test"].astype(str))) for side in sides}
    listing = "; ".join(f"{c} ({s}): {', '.join(t)}" for (c, s), t in tests.items())
    return ("No verdict: no two sides that can be compared (two controllers of one source, or one controller's "
            f"hardware and simulation) ran the same test: {listing}.")


def verdict_frame(rows: list[dict]) -> pd.DataFrame:
    """The verdict rows as a DataFrame, ``VERDICT_FIELDS`` first (e.g. for a CSV table)."""
    df = pd.DataFrame(rows)
    if df.empty:
        return pd.DataFrame(columns=VERDICT_FIELDS + EXTRA_FIELDS)
    return df[VERDICT_FIELDS + [c for c in df.columns if c not in VERDICT_FIELDS]]


__all__ = [
    "EXTRA_FIELDS",
    "VERDICT_FIELDS",
    "VERDICT_NUMBERS",
    "candidates",
    "decide",
    "side_label",
    "verdict_frame",
    "verdict_rows",
    "why_no_verdict",
]
