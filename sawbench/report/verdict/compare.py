"""The descriptive comparisons beside the verdict: push condition by condition, and hardware against simulation.

The verdict compares every metric once per group (:mod:`sawbench.report.verdict.rows`);
these tables add what it does not say.

- ``comparisons`` (:func:`push_condition_comparisons`): push success of two sides in
  each push condition, and pooled over the conditions both ran in each direction, with
  Fisher's exact test. These are descriptive, outside the Holm family: one condition has at
  most 5 trials and, with stop-at-first-failure, at most one failure, so its p-value cannot
  go below 1/6 (``DESCRIPTIVE_NOTE``, stated once for the table).
- ``sim_vs_hardware`` (:func:`sim_vs_hardware`): the verdict's hardware-against-simulation
  rows of each controller side by side; a gap is *flagged* when the row is a finding (its
  Holm-adjusted p is below ``ALPHA``) or when the relative difference |hw - sim| / |hw|
  reaches ``GAP_THRESHOLD`` (10 %), e.g. 1.13 m/s on hardware against 0.97 m/s in simulation.

Every difference is a minus b (hardware minus simulation), as in the verdict.
"""
from __future__ import annotations

from itertools import combinations

import numpy as np
import pandas as pd
from scipy import stats as _st

from sawbench.report.metrics.registry import MetricId
from sawbench.report.metrics.values import push_trials
from sawbench.report.stats.core import FISHER, fisher_exact_tests

ALPHA = 0.05
GAP_THRESHOLD = 0.10
COMPARISON_COLUMNS = [
    "kind", "metric", "condition", "controller_a", "source_a", "controller_b", "source_b",
    "n_a", "n_b", "value_a", "value_b", "difference", "statistic_name", "statistic", "p_value", "test", "note",
]
SIM_HW_COLUMNS = ["controller", "metric", "group", "hardware", "sim", "difference", "relative_difference",
                  "n_hardware", "n_sim", "p_value", "p_value_holm", "claim", "significant", "exceeds_threshold",
                  "flagged", "note"]
#: Why the per-condition Fisher tests are descriptive (said once, for the whole table).
DESCRIPTIVE_NOTE = ("descriptive, outside the Holm family: one condition has at most 5 trials and, with "
                    "stop-at-first-failure, at most one failure, so p cannot go below 1/6; the verdict compares "
                    "each metric once")


def _num(v: float) -> str:
    return f"{v:g}"


def _nums(col: pd.Series) -> pd.Series:
    """``col.map(_num)``, formatting each distinct value once."""
    codes, uniques = pd.factorize(col, use_na_sentinel=True)
    text = np.array([_num(u) for u in uniques] + [_num(np.nan)], dtype=object)
    return pd.Series(text[codes], index=col.index, dtype=object)


def _counts(run: pd.DataFrame) -> pd.DataFrame:
    """Successes and trials per side and condition, with the condition's label and direction."""
    run = run.assign(ok=(~run["fell"].astype(bool)).astype(int),
                     condition=run["direction"].astype(str) + ", " + _nums(run["force_n"]) + " N, "
                     + _nums(run["duration_ms"]) + " ms")
    return run.groupby(["controller", "source", "direction", "condition"], sort=True).agg(
        k=("ok", "sum"), n=("ok", "size")).reset_index()


def _pairs(counts: pd.DataFrame) -> list[tuple[str, tuple[str, str], tuple[str, str]]]:
    sides = set(zip(counts["controller"], counts["source"]))
    out = []
    for src in sorted({s for _, s in sides}):
        out += [("controllers", (a, src), (b, src)) for a, b in combinations(sorted(c for c, s in sides if s == src), 2)]
    for ctrl in sorted({c for c, _ in sides}):
        if (ctrl, "hardware") in sides and (ctrl, "sim") in sides:
            out.append(("sim_vs_hardware", (ctrl, "hardware"), (ctrl, "sim")))
    return out


def push_condition_comparisons(records: pd.DataFrame) -> pd.DataFrame:
    """Push success of every pair of sides per condition and pooled per direction (see the module docstring).

    Pairs are those of the verdict: two controllers within one source, and one controller's
    hardware against its simulation.
    """
    run = push_trials(records)
    if run.empty:
        return pd.DataFrame(columns=COMPARISON_COLUMNS)
    counts = _counts(run)
    by_side = {side: g.set_index("condition") for side, g in counts.groupby(["controller", "source"], sort=True)}
    rows, tables = [], []
    for kind, a, b in _pairs(counts):
        ga, gb = by_side[a], by_side[b]
        shared = ga.index.intersection(gb.index)
        if shared.empty:
            continue
        ga, gb = ga.loc[shared], gb.loc[shared]
        scopes = [(cond, np.asarray(shared == cond)) for cond in shared]
        for d in sorted(set(ga["direction"])):
            scopes.append((f"{d}, pooled over the conditions both ran", (ga["direction"] == d).to_numpy()))
        for label, sel in scopes:
            ka, na, kb, nb = (int(g[c].to_numpy()[sel].sum()) for g in (ga, gb) for c in ("k", "n"))
            rows.append({"kind": kind, "metric": MetricId.PUSH_SUCCESS.value, "condition": label, "controller_a": a[0],
                         "source_a": a[1], "controller_b": b[0], "source_b": b[1], "n_a": na, "n_b": nb,
                         "value_a": ka / na, "value_b": kb / nb, "difference": ka / na - kb / nb,
                         "statistic_name": "odds ratio"})
            tables.append((ka, na, kb, nb))
    for row, res in zip(rows, fisher_exact_tests(tables)):
        row.update(statistic=res.statistic, p_value=res.p_value, test=res.test, note=res.note or "")
    return pd.DataFrame(rows, columns=COMPARISON_COLUMNS)


def sim_vs_hardware(verdict_rows, threshold: float = GAP_THRESHOLD) -> pd.DataFrame:
    """The verdict's hardware-against-simulation rows side by side, with the gap flags.

    ``difference`` = hardware - sim; ``relative_difference`` = difference / |hardware|;
    ``significant``: the row is a finding of its Holm family; ``note``: the row's reason.
    """
    rows = [r for r in (verdict_rows or []) if r.get("kind") == "sim_vs_hardware"]
    if not rows:
        return pd.DataFrame(columns=SIM_HW_COLUMNS)
    out = []
    for r in rows:
        hw, sim = float(r["value_a"]), float(r["value_b"])
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = (hw - sim) / abs(hw) if hw else np.nan
        significant = r.get("claim") == "finding"
        exceeds = bool(abs(rel) >= threshold) if not np.isnan(rel) else False
        out.append({"controller": str(r["a"]).rsplit(" (", 1)[0], "metric": r["metric"], "group": r["group"],
                    "hardware": hw, "sim": sim, "difference": hw - sim, "relative_difference": rel,
                    "n_hardware": r["n_a"], "n_sim": r["n_b"], "p_value": r["p_value"],
                    "p_value_holm": r["p_value_holm"], "claim": r.get("claim"), "significant": significant,
                    "exceeds_threshold": exceeds, "flagged": significant or exceeds, "note": r.get("reason") or ""})
    return pd.DataFrame(out, columns=SIM_HW_COLUMNS)


def mean_t_interval(mean: float, std: float, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided t-interval mean ± t(n-1)·s/√n from summary values; NaN with fewer than 2 trials."""
    if pd.isna(n) or int(n) < 2 or pd.isna(mean) or pd.isna(std):
        return np.nan, np.nan
    half = float(_st.t.ppf(0.5 + confidence / 2.0, int(n) - 1)) * float(std) / np.sqrt(int(n))
    return float(mean) - half, float(mean) + half


def velocity_command_straddle(velocity: pd.DataFrame, confidence: float = 0.95) -> list[str]:
    """Controllers whose hardware and simulated velocities lie on opposite sides of the command.

    A side counts only when its 95 % t-interval of the mean velocity excludes the commanded
    speed (hardware 1.01 m/s with interval 0.990-1.040 is *not* overshooting). Each message
    gives both means with their intervals.
    """
    msgs = []
    if velocity.empty:
        return msgs
    for (ctrl, cmd, dur), g in velocity.groupby(["controller", "commanded_m_s", "duration_s"]):
        rows = {r["source"]: r for _, r in g.iterrows()}
        if "hardware" not in rows or "sim" not in rows or not cmd > 0:
            continue
        side, text = {}, {}
        for src in ("hardware", "sim"):
            r = rows[src]
            lo, hi = mean_t_interval(r["velocity_m_s_mean"], r["velocity_m_s_std"], r["trials"], confidence)
            side[src] = 1 if lo > cmd else (-1 if hi < cmd else 0)
            text[src] = f"{r['velocity_m_s_mean']:.2f} m/s ({lo:.2f}-{hi:.2f})"
        if side["hardware"] * side["sim"] < 0:
            over = "hardware" if side["hardware"] > 0 else "simulation"
            under = "simulation" if over == "hardware" else "hardware"
            msgs.append(f"{ctrl}: {text['hardware']} on hardware vs {text['sim']} in simulation for a "
                        f"{cmd:g} m/s x {dur:g} s command: {over} overshoots and {under} undershoots "
                        f"(each {confidence:.0%} interval excludes the command)")
    return msgs


__all__ = [
    "ALPHA",
    "COMPARISON_COLUMNS",
    "DESCRIPTIVE_NOTE",
    "FISHER",
    "GAP_THRESHOLD",
    "SIM_HW_COLUMNS",
    "mean_t_interval",
    "push_condition_comparisons",
    "sim_vs_hardware",
    "velocity_command_straddle",
]
