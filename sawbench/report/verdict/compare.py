"""Comparisons: controller against controller, and simulation against hardware.

Success (push) is compared with Fisher's exact test per condition and pooled over the
conditions both groups ran; continuous metrics (|angular error|, drift, velocity, J/m)
with Welch's t-test or the Mann-Whitney U test, named in every row.

Holm family: ``p_value_holm`` adjusts over the rows of one kind (controllers, or
simulation against hardware) that are in the family (``in_holm_family``): the pooled push
tests and the continuous metrics. Per-condition Fisher tests are descriptive and stay
outside the family (``p_value_holm`` empty, ``note`` says why): a condition has at most 5
trials and, with stop-at-first-failure, at most one failure, so its p-value cannot go
below 1/6; in the family such tests only dilute the tests that can find something. The
raw p-value is the test's own.

Simulation against hardware puts the two sources of one controller side by side; a gap
is *flagged* when the test finds it significant after Holm's adjustment
(``p_value_holm`` < ``ALPHA``) or when the relative difference |hw - sim| / |hw| reaches
``GAP_THRESHOLD`` (10 %), e.g. 1.13 m/s on hardware against 0.97 m/s in simulation.
"""
from __future__ import annotations

from itertools import combinations

import numpy as np
import pandas as pd

from scipy import stats as _st

from sawbench.report.metrics.continuous import energy_trials
from sawbench.report.metrics.frame import RUN, prepare
from sawbench.report.stats.core import FISHER, continuous_test, fisher_exact_tests, holm_adjust

ALPHA = 0.05
GAP_THRESHOLD = 0.10
COMPARISON_COLUMNS = [
    "kind", "metric", "condition", "controller_a", "source_a", "controller_b", "source_b",
    "n_a", "n_b", "value_a", "value_b", "difference", "statistic_name", "statistic", "p_value",
    "p_value_holm", "test", "note", "in_holm_family",
]
SIM_HW_COLUMNS = ["controller", "metric", "condition", "hardware", "sim", "difference",
                  "relative_difference", "n_hardware", "n_sim", "p_value", "p_value_holm", "test",
                  "significant", "exceeds_threshold", "flagged", "note"]
#: Why a per-condition Fisher test is outside the Holm family (the row's ``note``).
DESCRIPTIVE_NOTE = ("descriptive, outside the Holm family: one condition has at most 5 trials and, with "
                    "stop-at-first-failure, at most one failure, so p cannot go below 1/6")
CONTINUOUS_METRICS = {
    "rotation_abs_angle_error_deg": "|angular error| (deg)",
    "rotation_drift_m": "drift (m)",
    "velocity_m_s": "velocity (m/s)",
    "energy_j_per_m": "energy (J/m)",
}


def _num(v: float) -> str:
    return f"{v:g}"


def _nums(col: pd.Series) -> pd.Series:
    """``col.map(_num)``, formatting each distinct value once."""
    codes, uniques = pd.factorize(col, use_na_sentinel=True)
    text = np.array([_num(u) for u in uniques] + [_num(np.nan)], dtype=object)
    return pd.Series(text[codes], index=col.index, dtype=object)


def trial_values(records: pd.DataFrame) -> pd.DataFrame:
    """Long table of per-trial values: controller, source, metric, condition, value.

    Push trials give value 1 (did not fall) or 0; the other metrics their measurement.
    Only run trials appear.
    """
    parts = []
    push = prepare(records, "push")
    # the rows of the columns used only: selecting rows of every (Arrow string) column is the slow part
    push = push.loc[(push["status"] == RUN) & push["fell"].notna(),
                    ["controller", "source", "direction", "force_n", "duration_ms", "fell"]]
    if not push.empty:
        parts.append(pd.DataFrame({
            "controller": push["controller"], "source": push["source"], "metric": "push_success",
            "direction": push["direction"],
            "condition": push["direction"].astype(str) + ", " + _nums(push["force_n"]) + " N, "
            + _nums(push["duration_ms"]) + " ms",
            "value": (~push["fell"].astype(bool)).astype(float)}))
    rot = prepare(records, "rotation")
    rot = rot.loc[(rot["status"] == RUN) & rot["angle_error_deg"].notna(),
                  ["controller", "source", "omega_rad_s", "duration_s", "angle_error_deg", "drift_m"]]
    if not rot.empty:
        cond = _nums(rot["omega_rad_s"]) + " rad/s x " + _nums(rot["duration_s"]) + " s"
        for metric, vals in (("rotation_abs_angle_error_deg", rot["angle_error_deg"].abs()),
                             ("rotation_drift_m", rot["drift_m"])):
            parts.append(pd.DataFrame({"controller": rot["controller"], "source": rot["source"],
                                       "metric": metric, "condition": cond, "value": vals}))
    vel = prepare(records, "velocity")
    vel = vel.loc[(vel["status"] == RUN) & vel["distance_m"].notna(),
                  ["controller", "source", "velocity_x_m_s", "velocity_y_m_s", "duration_s", "distance_m"]]
    if not vel.empty:
        parts.append(pd.DataFrame({
            "controller": vel["controller"], "source": vel["source"], "metric": "velocity_m_s",
            "condition": _walk_condition(vel), "value": vel["distance_m"] / vel["duration_s"]}))
    en = energy_trials(records)
    if not en.empty:
        parts.append(pd.DataFrame({
            "controller": en["controller"], "source": en["source"], "metric": "energy_j_per_m",
            "condition": _walk_condition(en) + ", " + en["work_definition"].astype(str),
            "value": en["energy_j_per_m"]}))
    if not parts:
        return pd.DataFrame(columns=["controller", "source", "metric", "condition", "value", "direction"])
    out = pd.concat(parts, ignore_index=True)
    return out[out["value"].notna()]


def _walk_condition(df: pd.DataFrame) -> pd.Series:
    return ("vx " + _nums(df["velocity_x_m_s"].fillna(0)) + ", vy " + _nums(df["velocity_y_m_s"].fillna(0))
            + " m/s x " + _nums(df["duration_s"]) + " s")


def _compare(a: np.ndarray, b: np.ndarray, metric: str, kind: str) -> dict:
    if metric == "push_success":
        return _success_row(int(a.sum()), int(a.size), int(b.sum()), int(b.size))
    r = continuous_test(a, b, kind)
    va, vb = float(np.mean(a)), float(np.mean(b))
    return dict(n_a=int(a.size), n_b=int(b.size), value_a=va, value_b=vb, difference=va - vb,
                statistic_name="t" if kind == "welch" else "U", statistic=r.statistic, p_value=r.p_value,
                test=r.test, note=r.note)


def _success_row(ka: int, na: int, kb: int, nb: int) -> dict:
    """A success comparison from its counts; its Fisher test is filled in by :func:`_fill_fisher`.

    The success rates are ``k / n`` (the mean of the 0/1 values, exactly).
    """
    va, vb = ka / na, kb / nb
    return dict(n_a=na, n_b=nb, value_a=va, value_b=vb, difference=va - vb, statistic_name="odds ratio",
                _table=(ka, na, kb, nb))


def _fill_fisher(rows: list[dict]) -> list[dict]:
    """Fisher's exact test for every success row at once (:func:`fisher_exact_many`)."""
    todo = [r for r in rows if "_table" in r]
    for r, res in zip(todo, fisher_exact_tests([r.pop("_table") for r in todo])):
        r.update(statistic=res.statistic, p_value=res.p_value, test=res.test, note=res.note)
    return rows


def group_arrays(values: pd.DataFrame, keys: list[str], column: str = "value") -> dict[tuple, np.ndarray]:
    """``column`` as a float array per group of ``keys``: the same keys, order and arrays as
    iterating ``values.groupby(keys, sort=True)``, from one stable sort instead of a frame per group.
    """
    gb = values.groupby(keys, sort=True)
    labels = gb.size().index
    codes = gb.ngroup().to_numpy(dtype=float, na_value=np.nan)
    keep = ~np.isnan(codes)
    codes = codes[keep].astype(np.int64)
    vals = values[column].to_numpy(float)[keep]
    order = np.argsort(codes, kind="stable")
    counts = np.bincount(codes, minlength=len(labels))
    parts = np.split(vals[order], np.cumsum(counts)[:-1]) if len(labels) else []
    return {(k if isinstance(k, tuple) else (k,)): v for k, v in zip(labels, parts)}


def _pairs_in(values: pd.DataFrame, pair_key: str, fixed_key: str, kind: str, pairs=None) -> list[dict]:
    """Compare every pair of ``pair_key`` groups within each (metric, condition, fixed_key)."""
    rows = []
    arrays = group_arrays(values, ["metric", "condition", fixed_key, pair_key])
    by_cond: dict[tuple, list] = {}
    for (metric, cond, fixed, member) in arrays:
        by_cond.setdefault((metric, cond, fixed), []).append(member)
    for (metric, cond, fixed), members in by_cond.items():
        candidate = pairs if pairs is not None else combinations(sorted(members), 2)
        for a, b in candidate:
            if a not in members or b not in members:
                continue
            res = _compare(arrays[(metric, cond, fixed, a)], arrays[(metric, cond, fixed, b)], metric, kind)
            rows.append(dict(metric=metric, condition=cond, a=a, b=b, fixed=fixed, **res))
    return rows


def _pooled_push(values: pd.DataFrame, pair_key: str, fixed_key: str, pairs=None) -> list[dict]:
    """Fisher's test on push success pooled over the conditions both groups ran.

    Per pair, over all shared conditions and over the shared conditions of each direction.
    Only the successes and trials per condition matter, so they are counted once.
    """
    push = values[values["metric"] == "push_success"]
    rows = []
    if push.empty:
        return rows
    counts = push.groupby([fixed_key, pair_key, "condition"], sort=True, observed=True).agg(
        k=("value", "sum"), n=("value", "size"), direction=("direction", "first"))
    for fixed, grp in counts.groupby(level=0, sort=True):
        by_member = {m: g.droplevel([0, 1]) for m, g in grp.groupby(level=1, sort=True)}
        members = sorted(by_member)
        candidate = pairs if pairs is not None else combinations(members, 2)
        for a, b in candidate:
            if a not in by_member or b not in by_member:
                continue
            ga, gb = by_member[a], by_member[b]
            shared = ga.index.intersection(gb.index)
            if shared.empty:
                continue
            ga, gb = ga.loc[shared], gb.loc[shared]
            scopes = [("all shared conditions", np.ones(len(shared), bool))]
            dirs = ga["direction"].to_numpy()
            for d in sorted(set(dirs)):
                scopes.append((f"{d}, all shared conditions", dirs == d))
            ka, na, kb, nb = (g[c].to_numpy() for g in (ga, gb) for c in ("k", "n"))
            for label, sel in scopes:
                res = _success_row(int(ka[sel].sum()), int(na[sel].sum()), int(kb[sel].sum()), int(nb[sel].sum()))
                rows.append(dict(metric="push_success_pooled", condition=label, a=a, b=b, fixed=fixed, **res))
    return rows


def compare_controllers(records: pd.DataFrame, continuous: str = "welch",
                        values: pd.DataFrame | None = None) -> pd.DataFrame:
    """Every pair of controllers within each source, per condition and pooled (push).

    ``values`` (from :func:`trial_values`) may be passed to avoid recomputing them.
    """
    values = trial_values(records) if values is None else values
    rows = _fill_fisher(_pairs_in(values, "controller", "source", continuous)
                        + _pooled_push(values, "controller", "source"))
    out = pd.DataFrame([{**r, "kind": "controllers", "controller_a": r["a"], "controller_b": r["b"],
                         "source_a": r["fixed"], "source_b": r["fixed"]} for r in rows],
                       columns=COMPARISON_COLUMNS)
    return with_holm_family(out)[COMPARISON_COLUMNS]


def with_holm_family(rows: pd.DataFrame) -> pd.DataFrame:
    """Mark the Holm family and adjust over it (see the module docstring).

    Per-condition push rows (``metric == "push_success"``) are descriptive: outside the
    family, ``p_value_holm`` NaN, and ``DESCRIPTIVE_NOTE`` in ``note``.
    """
    out = rows.copy()
    if out.empty:
        out["in_holm_family"] = pd.Series(dtype=bool)
        out["p_value_holm"] = pd.Series(dtype=float)
        return out
    family = (out["metric"] != "push_success").to_numpy()
    out["in_holm_family"] = family
    p = out["p_value"].astype(float).to_numpy()
    out["p_value_holm"] = holm_adjust(np.where(family, p, np.nan))
    note = out["note"].fillna("").astype(str)
    out["note"] = np.where(family, note, np.where(note == "", DESCRIPTIVE_NOTE, note + "; " + DESCRIPTIVE_NOTE))
    return out


def compare_sources(records: pd.DataFrame, continuous: str = "welch",
                    values: pd.DataFrame | None = None) -> pd.DataFrame:
    """Hardware against simulation for each controller that has both, as comparison rows."""
    values = trial_values(records) if values is None else values
    pairs = [("hardware", "sim")]
    rows = _fill_fisher(_pairs_in(values, "source", "controller", continuous, pairs)
                        + _pooled_push(values, "source", "controller", pairs))
    out = pd.DataFrame([{**r, "kind": "sim_vs_hardware", "source_a": r["a"], "source_b": r["b"],
                         "controller_a": r["fixed"], "controller_b": r["fixed"]} for r in rows],
                       columns=COMPARISON_COLUMNS)
    return with_holm_family(out)[COMPARISON_COLUMNS]


def sim_vs_hardware(source_rows: pd.DataFrame, alpha: float = ALPHA,
                    threshold: float = GAP_THRESHOLD) -> pd.DataFrame:
    """Side-by-side table from :func:`compare_sources` rows, with the gap flags.

    ``difference`` = hardware - sim; ``relative_difference`` = difference / |hardware|.
    ``significant`` uses the Holm-adjusted p-value (``p_value_holm`` < ``alpha``), so
    descriptive per-condition rows (outside the family) are never called significant.
    ``note`` carries the test's note (e.g. too few trials for a test).
    """
    if source_rows.empty:
        return pd.DataFrame(columns=SIM_HW_COLUMNS)
    r = source_rows
    hw, sim = r["value_a"].astype(float), r["value_b"].astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = (hw - sim) / hw.abs()
    holm = r["p_value_holm"].astype(float)
    significant = holm < alpha
    exceeds = rel.abs() >= threshold
    out = pd.DataFrame({
        "controller": r["controller_a"], "metric": r["metric"], "condition": r["condition"],
        "hardware": hw, "sim": sim, "difference": hw - sim, "relative_difference": rel,
        "n_hardware": r["n_a"], "n_sim": r["n_b"], "p_value": r["p_value"], "p_value_holm": holm,
        "test": r["test"],
        "significant": significant, "exceeds_threshold": exceeds, "flagged": significant | exceeds,
        "note": r["note"],
    })
    return out[SIM_HW_COLUMNS].reset_index(drop=True)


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
    "FISHER",
    "GAP_THRESHOLD",
    "compare_controllers",
    "compare_sources",
    "sim_vs_hardware",
    "trial_values",
    "mean_t_interval",
    "velocity_command_straddle",
    "with_holm_family",
]
