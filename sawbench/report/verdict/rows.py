"""The verdict: which side is better on each metric, by how much, and how sure.

:func:`verdict_rows` compares, per metric and group, every pair of controllers within one
source, and each controller's hardware trials against its simulated ones. Each row holds
both values, the effect (a minus b, or the ratio a / b for impulse tolerance) with its
95 % interval, the test and its p-value, the Holm-adjusted p-value, the better side and
one generated sentence. The fields are ``VERDICT_FIELDS`` (the ``summary.json`` contract,
docs/summary-json.md) followed by ``kind``, ``method``, ``n_a``, ``n_b`` and ``command_m_s`` (velocity rows).

Metrics, groups and effects:

- ``push_impulse_tolerance`` per direction: J50 of each side and their ratio from the
  push comparison model (:mod:`sawbench.report.verdict.pushmodel`), likelihood-ratio test of the
  side term (penalised under separation). Higher is better.
- ``push_success``, group ``all``: success rate over the push conditions both sides ran,
  difference with Newcombe's hybrid score interval, Fisher's exact test. Higher is better.
- ``rotation_abs_error_deg`` and ``rotation_drift_m`` per duration ("5 s"), and
  ``energy_j_per_m`` and ``cost_of_transport`` per walk (``all`` when the records hold one
  walk condition): difference of means with Welch's interval and Welch's test, or with
  ``continuous_test="mannwhitney"`` the Hodges-Lehmann shift with its interval and the
  Mann-Whitney test (values are then medians). Lower is better.
- ``velocity_m_s`` per walk: better is closer to the commanded speed. Each trial's
  velocity v is turned into its distance from the command on the side where that side's
  mean lies, e = s (v - v_cmd) with s the sign of (mean v - v_cmd); the effect is e_a - e_b
  (negative: a is closer), with the same interval and test as the other continuous
  metrics. When both means lie on the same side of the command this is the difference of
  velocities up to its sign; when they straddle it, it compares |v - v_cmd| honestly
  instead of calling one "overshooting" without a test. ``value_a``/``value_b`` are the
  velocities.

``better`` names the better side only when the interval excludes no difference (0, or 1
for a ratio); otherwise it is None and the sentence says "no detectable difference".
``p_value_holm`` is Holm's adjustment over the headline tests of one kind (the rows of
``kind`` "controllers", and separately those of "sim_vs_hardware"), one test per row; the
per-condition Fisher tests of the comparisons table are not in it. Infinite values stay
float inf; undefined ones are NaN with ``reason``.
"""
from __future__ import annotations

import math
from itertools import combinations

import numpy as np
import pandas as pd

from sawbench.report.metrics.continuous import energy_trials
from sawbench.report.stats.effects import Effect, hodges_lehmann, mean_difference, rate_difference
from sawbench.report.metrics.frame import RUN, prepare
from sawbench.report.verdict.pushmodel import push_model_comparisons
from sawbench.report.verdict.reasons import join_side_notes, split_notes
from sawbench.report.stats.core import (CONFIDENCE, CONTINUOUS_TESTS, continuous_test as run_test,
                                   fisher_exact_tests, holm_adjust)

VERDICT_FIELDS = ["metric", "group", "a", "b", "value_a", "value_b", "unit", "effect", "estimate", "ci_low",
                  "ci_high", "test", "p_value", "p_value_holm", "better", "statement", "reason"]
#: Verdict fields that hold numbers: each is a number, "inf"/"-inf", or null with a ``reason``.
VERDICT_NUMBERS = ("value_a", "value_b", "estimate", "ci_low", "ci_high", "p_value", "p_value_holm")
EXTRA_FIELDS = ["kind", "method", "n_a", "n_b", "command_m_s"]
METRICS = ("push_impulse_tolerance", "push_success", "rotation_abs_error_deg", "rotation_drift_m",
           "velocity_m_s", "energy_j_per_m", "cost_of_transport")
#: +1: higher is better; -1: lower is better (velocity: lower distance from the command).
BETTER_DIRECTION = {"push_impulse_tolerance": 1, "push_success": 1, "rotation_abs_error_deg": -1,
                    "rotation_drift_m": -1, "velocity_m_s": -1, "energy_j_per_m": -1, "cost_of_transport": -1}
UNITS = {"push_impulse_tolerance": "N·s", "push_success": "", "rotation_abs_error_deg": "deg",
         "rotation_drift_m": "m", "velocity_m_s": "m/s", "energy_j_per_m": "J/m", "cost_of_transport": ""}
NAMES = {"rotation_abs_error_deg": "|angular error|", "rotation_drift_m": "drift", "velocity_m_s": "velocity",
         "energy_j_per_m": "energy per metre", "cost_of_transport": "cost of transport",
         "push_success": "push success", "push_impulse_tolerance": "impulse tolerance"}
DIRECTION_WORDS = {"+x": "forward (+x)", "-x": "backward (-x)", "+y": "sideways (+y)", "-y": "sideways (-y)"}
ALPHA = 0.05


def side_label(controller: str, source: str) -> str:
    """The label of one side: controller and source, e.g. "single_contact (sim)"."""
    return f"{controller} ({source})"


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


def _p(p: float) -> str:
    if p is None or math.isnan(p):
        return "p undefined"
    return "p < 0.001" if p < 0.001 else f"p = {p:.2g}"


def _reason(*texts) -> str | None:
    """One reason from several notes, each part said once (None when there is none)."""
    parts = [p for t in texts if isinstance(t, str) for p in split_notes(t)]
    return "; ".join(dict.fromkeys(parts)) or None


def _tests(records: pd.DataFrame) -> set[str]:
    """The tests present in ``records`` (each distinct value converted once)."""
    return {str(t) for t in records["test"].dropna().unique()}


def _pairs(samples: pd.DataFrame):
    """(kind, (ctrl_a, src_a), (ctrl_b, src_b)) for every pair of sides present in ``samples``."""
    keys = samples[["controller", "source"]].drop_duplicates()
    sides = set(zip(keys["controller"], keys["source"]))
    out = []
    for src in sorted({s for _, s in sides}):
        ctrls = sorted(c for c, s in sides if s == src)
        out += [("controllers", (a, src), (b, src)) for a, b in combinations(ctrls, 2)]
    for ctrl in sorted({c for c, _ in sides}):
        if (ctrl, "hardware") in sides and (ctrl, "sim") in sides:
            out.append(("sim_vs_hardware", (ctrl, "hardware"), (ctrl, "sim")))
    return out


def _row(metric, group, kind, a, b, **kw) -> dict:
    row = {f: None for f in VERDICT_FIELDS + EXTRA_FIELDS}
    row.update(metric=metric, group=group, kind=kind, a=side_label(*a), b=side_label(*b), unit=UNITS[metric],
               effect="difference")
    row.update(kw)
    for f in ("value_a", "value_b", "estimate", "ci_low", "ci_high", "p_value", "p_value_holm", "command_m_s"):
        row[f] = math.nan if row[f] is None else float(row[f])
    return row


# -- push ------------------------------------------------------------------------------------


def _push_tolerance_rows(records: pd.DataFrame, confidence: float) -> list[dict]:
    rows = []
    for m in push_model_comparisons(records, confidence).to_dict("records"):
        if m["kind"] == "controllers":
            a, b = (m["a"], m["fixed"]), (m["b"], m["fixed"])
        else:
            a, b = (m["fixed"], m["a"]), (m["fixed"], m["b"])
        rows.append(_row("push_impulse_tolerance", m["direction"], m["kind"], a, b, value_a=m["j50_a"],
                         value_b=m["j50_b"], effect="ratio", estimate=m["ratio"], ci_low=m["ratio_low"],
                         ci_high=m["ratio_high"], test=m["test"] or "likelihood-ratio test of the side term",
                         p_value=m["p_value"], n_a=m["n_a"], n_b=m["n_b"],
                         method=f"{m['model']}; {m['method']}; {m['ratio_method']}" if m["method"] else "",
                         reason=_reason(m["reason"], join_side_notes(m["reason_a"], m["reason_b"], sides=(m["a"], m["b"])))))
    return rows


def _push_success_rows(records: pd.DataFrame, confidence: float) -> list[dict]:
    df = prepare(records, "push")
    # only the columns used below: selecting rows of every (Arrow string) column is the slow part
    run = df.loc[(df["status"] == RUN) & df["fell"].notna(),
                 ["controller", "source", "direction", "force_n", "duration_ms", "fell"]].copy()
    if run.empty:
        return []
    run["ok"] = (~run["fell"].astype(bool)).astype(int)
    # successes and trials per side and condition: all a pooled comparison needs
    counts = run.groupby(["controller", "source", "direction", "force_n", "duration_ms"], sort=True,
                         observed=True)["ok"].agg(["sum", "size"])
    # per side: condition -> (successes, trials), as Python ints (the sums below are exact)
    by_side: dict[tuple, dict] = {}
    for (ctrl, src, *cond), k, n in zip(counts.index, counts["sum"].tolist(), counts["size"].tolist()):
        by_side.setdefault((ctrl, src), {})[tuple(cond)] = (int(k), int(n))
    pooled = []
    for kind, a, b in _pairs(run):
        ga, gb = by_side[a], by_side[b]
        shared = [c for c in ga if c in gb]
        pooled.append((kind, a, b, len(shared), sum(ga[c][0] for c in shared), sum(ga[c][1] for c in shared),
                       sum(gb[c][0] for c in shared), sum(gb[c][1] for c in shared)))
    tests = fisher_exact_tests([p[4:] for p in pooled])
    rows = []
    for (kind, a, b, n_shared, ka, na, kb, nb), test in zip(pooled, tests):
        eff = rate_difference(ka, na, kb, nb, confidence)
        rows.append(_row("push_success", "all", kind, a, b, value_a=ka / na if na else math.nan,
                         value_b=kb / nb if nb else math.nan, estimate=eff.estimate, ci_low=eff.ci_low,
                         ci_high=eff.ci_high, test=test.test, p_value=test.p_value, n_a=na, n_b=nb,
                         method=f"{eff.method}; pooled over the {n_shared} push conditions both sides ran",
                         reason=_reason(eff.reason, test.note,
                                        None if n_shared else "no push condition was run by both sides")))
    return rows


# -- continuous metrics ----------------------------------------------------------------------


def _walk_labels(df: pd.DataFrame, with_definition: bool) -> pd.Series:
    cmd = np.hypot(df["velocity_x_m_s"].fillna(0.0), df["velocity_y_m_s"].fillna(0.0))
    lateral = df["velocity_y_m_s"].fillna(0.0) != 0
    label = np.where(lateral, "vx " + df["velocity_x_m_s"].fillna(0).map("{:g}".format) + ", vy "
                     + df["velocity_y_m_s"].fillna(0).map("{:g}".format) + " m/s",
                     cmd.map("{:g}".format) + " m/s")
    label = pd.Series(label, index=df.index) + " x " + df["duration_s"].map("{:g}".format) + " s"
    if with_definition:
        label = label + ", " + df["work_definition"].astype(str)
    return label if label.nunique() > 1 else pd.Series("all", index=df.index)


def verdict_samples(records: pd.DataFrame) -> pd.DataFrame:
    """Per-trial values of the continuous verdict metrics.

    Columns: metric, group, controller, source, value, command_m_s (velocity only).
    Only run trials; a walk with no forward distance has no energy per metre.
    """
    parts = []
    tests = _tests(records)
    rot = prepare(records, "rotation") if "rotation" in tests else pd.DataFrame()
    if not rot.empty:
        rot = rot.loc[(rot["status"] == RUN) & rot["angle_error_deg"].notna(),
                      ["controller", "source", "omega_rad_s", "duration_s", "angle_error_deg", "drift_m"]]
    if not rot.empty:
        one_rate = rot["omega_rad_s"].nunique() == 1
        group = rot["duration_s"].map("{:g} s".format)
        if not one_rate:
            group = rot["omega_rad_s"].map("{:g} rad/s x ".format) + group
        for metric, vals in (("rotation_abs_error_deg", rot["angle_error_deg"].abs()),
                             ("rotation_drift_m", rot["drift_m"])):
            parts.append(pd.DataFrame({"metric": metric, "group": group, "controller": rot["controller"],
                                       "source": rot["source"], "value": vals, "command_m_s": math.nan}))
    vel = prepare(records, "velocity") if "velocity" in tests else pd.DataFrame()
    if not vel.empty:
        vel = vel.loc[(vel["status"] == RUN) & vel["distance_m"].notna() & (vel["duration_s"] > 0),
                      ["controller", "source", "velocity_x_m_s", "velocity_y_m_s", "duration_s", "distance_m"]]
    if not vel.empty:
        parts.append(pd.DataFrame({
            "metric": "velocity_m_s", "group": _walk_labels(vel, False), "controller": vel["controller"],
            "source": vel["source"], "value": vel["distance_m"] / vel["duration_s"],
            "command_m_s": np.hypot(vel["velocity_x_m_s"].fillna(0.0), vel["velocity_y_m_s"].fillna(0.0))}))
    en = energy_trials(records)
    if not en.empty:
        group = _walk_labels(en, True)
        for metric in ("energy_j_per_m", "cost_of_transport"):
            parts.append(pd.DataFrame({"metric": metric, "group": group, "controller": en["controller"],
                                       "source": en["source"], "value": en[metric], "command_m_s": math.nan}))
    if not parts:
        return pd.DataFrame(columns=["metric", "group", "controller", "source", "value", "command_m_s"])
    out = pd.concat(parts, ignore_index=True)
    out["controller"] = out["controller"].astype(str)
    out["source"] = out["source"].astype(str)
    return out


def _effect(x: np.ndarray, y: np.ndarray, kind: str, confidence: float) -> Effect:
    return mean_difference(x, y, confidence) if kind == "welch" else hodges_lehmann(x, y, confidence)


def _centre(v: np.ndarray, kind: str) -> float:
    if v.size == 0:
        return math.nan
    return float(np.mean(v)) if kind == "welch" else float(np.median(v))


def _continuous_rows(samples: pd.DataFrame, kind: str, confidence: float) -> list[dict]:
    rows = []
    for (metric, group), grp in samples.groupby(["metric", "group"], sort=False):
        # each side's values (and commands) in record order, split once
        sides = {side: (g["value"].to_numpy(float), g["command_m_s"].to_numpy(float))
                 for side, g in grp.groupby(["controller", "source"], sort=False)}
        for pair_kind, a, b in _pairs(grp):
            (va, cmd_a), (vb, _) = sides[a], sides[b]
            missing = None
            if metric == "cost_of_transport":
                if np.isnan(va).all() or np.isnan(vb).all():
                    missing = "robot mass unknown for a side: no cost of transport"
                va, vb = va[~np.isnan(va)], vb[~np.isnan(vb)]
            extra = None
            if metric == "velocity_m_s":
                cmd = float(cmd_a[0])
                sa = 1.0 if np.mean(va) >= cmd else -1.0
                sb = 1.0 if np.mean(vb) >= cmd else -1.0
                x, y = sa * (va - cmd), sb * (vb - cmd)
                extra = cmd
            else:
                x, y = va, vb
            eff = _effect(x, y, kind, confidence)
            test = run_test(x, y, kind)
            row = _row(metric, group, pair_kind, a, b, value_a=_centre(va, kind), value_b=_centre(vb, kind),
                       estimate=eff.estimate, ci_low=eff.ci_low, ci_high=eff.ci_high, test=test.test,
                       p_value=test.p_value, n_a=int(va.size), n_b=int(vb.size), method=eff.method,
                       reason=_reason(missing, eff.reason, test.note))
            if extra is not None:
                row["command_m_s"] = extra
                row["method"] = (f"{eff.method}, on each trial's distance from the {extra:g} m/s command "
                                 "(on the side of that side's mean)")
            rows.append(row)
    return rows


# -- better, Holm, statements ----------------------------------------------------------------


def _better(row: dict) -> str | None:
    lo, hi = row["ci_low"], row["ci_high"]
    if math.isnan(lo) or math.isnan(hi):
        return None
    null = 1.0 if row["effect"] == "ratio" else 0.0
    direction = BETTER_DIRECTION[row["metric"]]
    if lo > null:
        return row["a"] if direction > 0 else row["b"]
    if hi < null:
        return row["b"] if direction > 0 else row["a"]
    return None


def _name(label: str, row: dict) -> str:
    """A side's name in a sentence: the controller alone when both sides share the source."""
    if row["kind"] == "controllers":
        return label.rsplit(" (", 1)[0]
    return label


def _holm_tail(row: dict) -> str:
    ph = row["p_value_holm"]
    if row["better"] is not None and not math.isnan(ph) and ph >= ALPHA:
        return f"; not significant after Holm's adjustment (Holm {_p(ph)})"
    return ""


TEST_WORDS = {"Welch": "Welch", "Mann-Whitney": "Mann-Whitney", "Fisher": "Fisher"}


def _test_word(row: dict) -> str:
    if row["metric"] == "push_impulse_tolerance":
        return "likelihood-ratio"
    for key, word in TEST_WORDS.items():
        if (row["test"] or "").startswith(key):
            return word
    return "test"


def _winner_terms(row: dict) -> tuple[str, str, str, str, float, str]:
    """(winner, loser, winner's value, loser's value, amount better, its interval) for a difference row."""
    a_wins = row["better"] == row["a"]
    direction = BETTER_DIRECTION[row["metric"]]
    f = direction if a_wins else -direction  # amount better = f * (a - b)
    lo, hi = sorted((f * row["ci_low"], f * row["ci_high"]))
    win, lose = (row["a"], row["b"]) if a_wins else (row["b"], row["a"])
    vw, vl = (row["value_a"], row["value_b"]) if a_wins else (row["value_b"], row["value_a"])
    return win, lose, _g(vw), _g(vl), f * row["estimate"], f"{_g(lo, 2)} to {_g(hi, 2)}"


def _interval(row: dict, invert: bool = False) -> str:
    lo, hi = row["ci_low"], row["ci_high"]
    if math.isnan(lo) or math.isnan(hi):
        return "interval undefined"
    if row["effect"] == "ratio":
        if invert:
            lo, hi = 1.0 / hi, 1.0 / lo
        return f"ratio {_g(lo, 2)}-{_g(hi, 2)}"
    return f"{_g(lo, 2)} to {_g(hi, 2)}"


def statement(row: dict) -> str:
    """One English sentence for a verdict row (see the module docstring)."""
    m, unit = row["metric"], row["unit"]
    u = f" {unit}" if unit else ""
    p = f"{_test_word(row)} {_p(row['p_value'])}"
    va, vb = _g(row["value_a"]), _g(row["value_b"])
    better = row["better"]
    if m == "push_impulse_tolerance":
        where = DIRECTION_WORDS.get(row["group"], row["group"])
        if math.isnan(row["estimate"]):
            return (f"impulse tolerance {where}: no J50 ratio ({row['reason'] or 'undefined'}; "
                    f"{p})")
        if better is None:
            return (f"no detectable difference in {where} impulse tolerance (J50 {va} vs {vb} N·s, "
                    f"{_interval(row)}, {p})")
        first_is_a = better == row["a"]
        r = row["estimate"] if first_is_a else 1.0 / row["estimate"]
        win, lose = (row["a"], row["b"]) if first_is_a else (row["b"], row["a"])
        vw, vl = (va, vb) if first_is_a else (vb, va)
        return (f"{_name(win, row)} withstands {_g(r, 2)}x the {where} impulse of {_name(lose, row)} "
                f"(J50 {vw} vs {vl} N·s, {_interval(row, not first_is_a)}, {p}{_holm_tail(row)})")
    est = row["estimate"]
    if math.isnan(est):
        return f"{NAMES[m]} ({row['group']}): no comparison ({row['reason'] or 'undefined'})"
    if m == "velocity_m_s":
        cmd = f"{row.get('command_m_s', math.nan):g}"
        if better is None:
            return (f"no detectable difference in velocity ({va} vs {vb} m/s; distance from the {cmd} m/s "
                    f"command differs by {_g(est, 2)} m/s, {_interval(row)}, {p})")
        win, lose, vw, vl, amount, ci = _winner_terms(row)
        return (f"{_name(win, row)} walks closer to the {cmd} m/s command than {_name(lose, row)} "
                f"({vw} vs {vl} m/s; {_g(amount, 2)} m/s closer, {ci}, {p}{_holm_tail(row)})")
    what = NAMES[m] + ("" if row["group"] == "all" else f" ({row['group']})")
    if better is None:
        return f"no detectable difference in {what} (difference {_g(est, 2)}{u}, {_interval(row)}, {p})"
    win, lose, vw, vl, amount, ci = _winner_terms(row)
    if m == "push_success":
        return (f"{_name(win, row)} survives more pushes than {_name(lose, row)} (success {vw} vs {vl} over the "
                f"conditions both ran, {_g(amount, 2)} higher, {ci}, {p}{_holm_tail(row)})")
    return (f"{_name(win, row)} has lower {what} than {_name(lose, row)} ({vw} vs {vl}{u}, "
            f"{_g(amount, 2)}{u} lower, {ci}, {p}{_holm_tail(row)})")


def _apply_holm(rows: list[dict]) -> None:
    for kind in ("controllers", "sim_vs_hardware"):
        idx = [i for i, r in enumerate(rows) if r["kind"] == kind]
        adj = holm_adjust([rows[i]["p_value"] for i in idx]) if idx else []
        for i, p in zip(idx, adj):
            rows[i]["p_value_holm"] = float(p)
            if math.isnan(p):
                rows[i]["reason"] = _reason(rows[i]["reason"], "no p-value, so no Holm-adjusted p-value")


def verdict_rows(records: pd.DataFrame, continuous_test: str = "welch",
                 confidence: float = CONFIDENCE) -> list[dict]:
    """The verdict for a records DataFrame (see the module docstring).

    ``continuous_test`` is "welch" (difference of means, Welch) or "mannwhitney"
    (Hodges-Lehmann shift, Mann-Whitney). Returns a list of dicts with ``VERDICT_FIELDS``
    then ``EXTRA_FIELDS``, in metric order.
    """
    if continuous_test not in CONTINUOUS_TESTS:
        raise ValueError(f"unknown continuous test {continuous_test!r}; available: {', '.join(CONTINUOUS_TESTS)}")
    tests = _tests(records) if "test" in records else set()
    rows = []
    if "push" in tests:
        rows += _push_tolerance_rows(records, confidence) + _push_success_rows(records, confidence)
    if tests & {"rotation", "velocity", "energy"}:
        rows += _continuous_rows(verdict_samples(records), continuous_test, confidence)
    _apply_holm(rows)
    for r in rows:
        r["better"] = _better(r)
        r["statement"] = statement(r)
    order = {m: i for i, m in enumerate(METRICS)}
    rows.sort(key=lambda r: (order[r["metric"]], r["kind"] != "controllers"))
    return rows


def verdict_frame(rows: list[dict]) -> pd.DataFrame:
    """The verdict rows as a DataFrame, ``VERDICT_FIELDS`` first (e.g. for a CSV table)."""
    df = pd.DataFrame(rows)
    if df.empty:
        return pd.DataFrame(columns=VERDICT_FIELDS + EXTRA_FIELDS)
    return df[VERDICT_FIELDS + [c for c in df.columns if c not in VERDICT_FIELDS]]


__all__ = [
    "EXTRA_FIELDS",
    "METRICS",
    "VERDICT_FIELDS",
    "side_label",
    "statement",
    "verdict_frame",
    "verdict_rows",
    "verdict_samples",
]
