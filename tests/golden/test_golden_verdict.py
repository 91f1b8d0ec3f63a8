"""The golden campaign folders reported; every verdict row against values computed here.

:func:`sawbench.report.build_report` runs on copies of ``tests/golden/campaign/`` (hardware)
and ``tests/golden/sim_campaign/`` (its simulated counterpart), both made by
``make_golden.py``, and each row of ``summary.json``'s ``verdict`` is compared with numbers
worked out in this file without sawbench's code. The outcomes are read from each folder's
``schedule.csv`` and ``store.sqlite`` with ``csv`` and ``sqlite3`` (latest version of each
trial), then

- the continuous metrics (|angular error| and drift per rotation duration, each walk's
  |velocity error| |d / t - 1 m/s|, J/m, cost of transport): Welch's difference, test and
  interval from the closed form (Welch-Satterthwaite df by hand, scipy only for the t
  distribution), the interval at the row's level; the median |angular error|: the
  Hodges-Lehmann shift and the Mann-Whitney test by enumerating every split of the ranks;
- push success over the conditions both sides ran: the Miettinen-Nurminen score statistic
  with the constrained proportions found by maximising the likelihood numerically, its
  interval by root-finding on that p-value;
- impulse tolerance per direction: Firth's penalised likelihood l + 1/2 log det I of the
  grouped trials on log impulse (this file's parametrisation: log(J / 30 N·s)), maximised
  with ``scipy.optimize.minimize``, free and with the ratio held (c2 = c1 log r); the
  penalised likelihood-ratio test of r = 1 and the profile interval of r; each side's
  status from its own trials (never fell, always fell, separated, too few impulses, a
  logistic fit in J by statsmodels placing J50 inside or outside the tested impulses);
- the family (one row per concept: the cost of transport where the mass is known, else
  energy per metre; the median never), Holm's step-down written out per kind, each row's
  level 1 - 0.05 p / a, and the claim.

Closed forms agree to 1e-9, optimised fits to 1e-6 (the score interval, found by root-finding
on a numerically maximised likelihood here, to 1e-7). Each ``statement`` is checked for its
claim and its numbers at the precision printed.

Three reports: the hardware folder alone; the same with ``robot_mass_kg`` (hardware records
carry no mass, so the cost of transport needs it); and both folders together, which adds
the simulated controller pair and the hardware-against-simulation rows (simulated records
carry the robot mass, the hardware ones do not: no cost of transport there).
"""
from __future__ import annotations

import csv
import itertools
import json
import math

import shutil
import sqlite3
import statistics
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from scipy import optimize
from scipy import stats

from sawbench.report import build_report

HERE = Path(__file__).resolve().parent
FOLDERS = {"hardware": HERE / "campaign", "sim": HERE / "sim_campaign"}
Z = statistics.NormalDist().inv_cdf(0.975)     # two-sided 95 %
G = 9.80665                                    # standard gravity (m/s^2): cost of transport W / (m g d)
MASS_KG = 48.0                                 # the robot mass given to the second report
METRICS = ["push_impulse_tolerance", "push_success", "rotation_abs_error_deg", "rotation_median_abs_error_deg",
           "rotation_drift_m", "velocity_abs_error_m_s", "energy_j_per_m", "cost_of_transport"]
NAMES = {"rotation_abs_error_deg": "|angular error|", "rotation_median_abs_error_deg": "median |angular error|",
         "rotation_drift_m": "drift", "velocity_abs_error_m_s": "|velocity error|", "energy_j_per_m": "energy per metre",
         "cost_of_transport": "cost of transport", "push_success": "push success"}
DIRECTION_WORDS = {"+x": "forward (+x)", "-y": "sideways (-y)"}
ALPHA = 0.05


# -- comparisons ------------------------------------------------------------------------------


def close(got, want, tol: float = 1e-9) -> bool:
    """Equal to ``tol`` (absolute up to 1, relative above)."""
    return got is not None and abs(got - want) <= tol * max(1.0, abs(want))


def shown(text: str, value: float, digits: int) -> bool:
    """``text`` is ``value`` rounded to ``digits`` significant digits (within half a unit of the last)."""
    unit = 10.0 ** (math.floor(math.log10(abs(value))) - digits + 1)
    return abs(float(text) - value) <= 0.5 * unit * (1 + 1e-9)


def p_shown(text: str, p: float) -> bool:
    """``text`` is the p-value as statements print it: "< 0.001", or "= " and two digits."""
    if p < 0.001:
        return text == "< 0.001"
    return text.startswith("= ") and shown(text[2:], p, 2)


# -- the folders' outcomes, read without sawbench ---------------------------------------------


def read_folder(folder: Path, source: str) -> list[dict]:
    """Every planned trial (schedule.csv) with the latest version of its record (store.sqlite)."""
    with open(folder / "schedule.csv", newline="", encoding="utf-8") as fh:
        plan = list(csv.DictReader(fh))
    with sqlite3.connect(f"file:{folder / 'store.sqlite'}?mode=ro", uri=True) as db:
        latest = {tid: json.loads(payload) for tid, payload in db.execute(
            "SELECT r.trial_id, r.payload FROM records r JOIN (SELECT trial_id, MAX(version) AS v FROM records "
            "GROUP BY trial_id) m ON r.trial_id = m.trial_id AND r.version = m.v")}
    out = []
    for row in plan:
        rec = latest.get(row["trial_id"])
        assert rec is None or rec["source"] == source
        out.append({**row, "status": rec["status"] if rec else "pending", "record": rec or {}})
    return out


TRIALS = {source: read_folder(folder, source) for source, folder in FOLDERS.items()}


def done(test: str, side: tuple[str, str]) -> list[dict]:
    controller, source = side
    return [t for t in TRIALS[source] if t["test"] == test and t["controller"] == controller and t["status"] == "done"]


def pushes(side) -> list[dict]:
    return [t for t in done("push", side) if t["record"].get("fell") is not None]


def impulse(t: dict) -> float:
    return float(t["force_n"]) * float(t["duration_ms"]) / 1000.0


def push_groups(direction: str, sa, sb) -> list[tuple[float, int, int, int]]:
    """[(impulse N·s, side b?, trials run, survived)] of the two sides' run pushes in ``direction``."""
    n, k = Counter(), Counter()
    for s, side in ((0, sa), (1, sb)):
        for t in pushes(side):
            if t["direction"] == direction:
                n[impulse(t), s] += 1
                k[impulse(t), s] += int(not t["record"]["fell"])
    return [(J, s, n[J, s], k[J, s]) for J, s in sorted(n)]


def rotation_values(side, duration: str, field: str) -> list[float]:
    return [t["record"][field] for t in done("rotation", side) if t["duration_s"] == duration]


def walks(side) -> list[dict]:
    """The done walks: distance, positive work, duration, commanded speed and recorded robot mass."""
    return [{"d": t["record"]["distance_m"], "w": t["record"]["positive_work_j"], "t": float(t["duration_s"]),
             "cmd": math.hypot(float(t["velocity_x_m_s"]), float(t["velocity_y_m_s"])),
             "mass": (t["record"].get("sim") or {}).get("robot_mass_kg")} for t in done("velocity", side)]


HW_A, HW_B, SIM_A, SIM_B = ("a", "hardware"), ("b", "hardware"), ("a", "sim"), ("b", "sim")


def test_what_the_stores_hold():
    """The grouped outcomes as make_golden.py states them, so the reading above is right."""
    assert push_groups("+x", HW_A, HW_B) == [(15.8, 0, 3, 3), (15.8, 1, 3, 3), (30.0, 0, 3, 3), (30.0, 1, 1, 0),
                                             (42.8, 0, 2, 1), (42.8, 1, 2, 1)]
    assert push_groups("-y", HW_A, HW_B) == [(15.8, 0, 3, 3), (15.8, 1, 2, 1), (30.0, 0, 2, 1), (30.0, 1, 1, 0),
                                             (42.8, 0, 1, 0), (42.8, 1, 1, 0)]
    assert push_groups("+x", SIM_A, SIM_B) == [(J, s, 3, 3) for J in (15.8, 30.0, 42.8) for s in (0, 1)]
    assert push_groups("-y", SIM_A, SIM_B) == [(15.8, 0, 3, 3), (15.8, 1, 2, 1), (30.0, 0, 3, 3), (30.0, 1, 3, 3),
                                               (42.8, 0, 3, 2), (42.8, 1, 1, 0)]
    assert rotation_values(HW_A, "5", "drift_m") == [0.05, 0.03]        # the corrected version
    assert rotation_values(HW_B, "5", "angle_error_deg") == [20.0]      # b's second 5 s trial is pending
    assert [(w["d"], w["w"]) for w in walks(HW_B)] == [(8.0, 1800.0), (8.5, 1900.0)]   # b's third walk aborted
    assert {w["mass"] for s in (SIM_A, SIM_B) for w in walks(s)} == {48.0}
    assert {w["mass"] for s in (HW_A, HW_B) for w in walks(s)} == {None}


# -- the expected rows ------------------------------------------------------------------------


def label(side) -> str:
    return f"{side[0]} ({side[1]})"


def pairs(sources) -> list[tuple[str, tuple, tuple]]:
    """(kind, side a, side b): the controller pair within each source, then hardware against sim."""
    out = [("controllers", ("a", s), ("b", s)) for s in sources]
    if len(sources) == 2:
        out += [("sim_vs_hardware", (c, "hardware"), (c, "sim")) for c in "ab"]
    return out


# -- continuous metrics: Welch and Mann-Whitney, by hand ----------------------------------------


def welch(x: list[float], y: list[float]) -> dict:
    """Difference of means, the two-sided p-value and the interval function, Welch-Satterthwaite df."""
    nx, ny = len(x), len(y)
    mx, my = sum(x) / nx, sum(y) / ny
    out = {"estimate": mx - my, "n": (nx, ny), "df": None}
    if nx < 2 or ny < 2:
        return {**out, "untestable": f"fewer than 2 trials a side ({nx} and {ny})"}
    vx = sum((v - mx) ** 2 for v in x) / (nx - 1)
    vy = sum((v - my) ** 2 for v in y) / (ny - 1)
    if vx == 0 and vy == 0:
        return {**out, "untestable": "both sides constant"}
    se2 = vx / nx + vy / ny
    df = se2 ** 2 / ((vx / nx) ** 2 / (nx - 1) + (vy / ny) ** 2 / (ny - 1))
    d, se = mx - my, math.sqrt(se2)
    return {**out, "df": df, "p_value": 2 * stats.t.sf(abs(d / se), df),
            "interval": lambda level: (d - stats.t.ppf(0.5 + level / 2, df) * se,
                                       d + stats.t.ppf(0.5 + level / 2, df) * se)}


def mann_whitney(x: list[float], y: list[float]) -> dict:
    """Hodges-Lehmann shift and the exact two-sided Mann-Whitney p-value, every split enumerated."""
    nx, ny = len(x), len(y)
    est = statistics.median([a - b for a in x for b in y])
    out = {"estimate": est, "n": (nx, ny)}
    if nx < 2 or ny < 2:
        return {**out, "untestable": f"fewer than 2 trials a side ({nx} and {ny})"}

    def p_of(shift: float) -> float:
        pooled = [a - shift for a in x] + list(y)
        r = stats.rankdata(pooled)
        w = sum(r[:nx])
        sums = [sum(r[i] for i in c) for c in itertools.combinations(range(len(pooled)), nx)]
        lo, hi = sum(s <= w + 1e-9 for s in sums) / len(sums), sum(s >= w - 1e-9 for s in sums) / len(sums)
        return min(1.0, 2 * min(lo, hi))

    return {**out, "p_value": p_of(0.0), "p_of": p_of}


def samples(metric: str, group: str, side) -> list[float]:
    if metric.startswith("rotation"):
        field = "drift_m" if metric == "rotation_drift_m" else "angle_error_deg"
        values = rotation_values(side, group.removesuffix(" s"), field)
        return values if field == "drift_m" else [abs(v) for v in values]
    if metric == "velocity_abs_error_m_s":
        return [abs(w["d"] / w["t"] - w["cmd"]) for w in walks(side)]
    if metric == "energy_j_per_m":
        return [w["w"] / w["d"] for w in walks(side)]
    return [w["w"] / (w["mass"] * G * w["d"]) for w in walks(side) if w["mass"]]


def continuous_row(metric: str, group: str, sa, sb) -> dict | None:
    xa, xb = samples(metric, group, sa), samples(metric, group, sb)
    if not xa or not xb:
        return None  # a side without values (no mass: no cost of transport): no row
    if metric == "rotation_median_abs_error_deg":
        row = mann_whitney(xa, xb)
        row.update(value_a=statistics.median(xa), value_b=statistics.median(xb), test="Mann-Whitney U test (two-sided)")
    else:
        row = welch(xa, xb)
        row.update(value_a=statistics.fmean(xa), value_b=statistics.fmean(xb), test="Welch's t-test (two-sided)")
    row["lower_is_better"] = True
    return row


def mw_interval(p_of, x, y, level: float) -> tuple[float, float]:
    """The shifts the exact test does not reject, scanned at every difference and between them."""
    d = sorted({a - b for a in x for b in y})
    pts = [d[0] - 1] + [v for i, v in enumerate(d) for v in (v, (v + d[i + 1]) / 2 if i + 1 < len(d) else v + 1)]
    ok = [p_of(s) >= 1 - level for s in pts]
    if not any(ok):
        return math.nan, math.nan
    first, last = ok.index(True), len(ok) - 1 - ok[::-1].index(True)
    lo = -math.inf if first == 0 else pts[first] if first % 2 else pts[first - 1]
    hi = math.inf if last == len(pts) - 1 else pts[last] if last % 2 else pts[last + 1]
    return (math.nan, math.nan) if lo == hi else (lo, hi)


# -- push success: the score test, constrained proportions maximised numerically -----------------


def constrained(ka, na, kb, nb, d) -> tuple[float, float]:
    lo, hi = max(0.0, d), min(1.0, 1.0 + d)

    def nll(qa):
        qb = qa - d
        return -sum(c * math.log(max(q, 1e-300)) for c, q in ((ka, qa), (na - ka, 1 - qa), (kb, qb), (nb - kb, 1 - qb))
                    if c)

    qa = optimize.minimize_scalar(nll, bounds=(lo + 1e-13, hi - 1e-13), method="bounded",
                                  options={"xatol": 1e-13}).x
    return qa, qa - d


def score_p(ka, na, kb, nb, d=0.0) -> float:
    qa, qb = ((ka + kb) / (na + nb),) * 2 if d == 0 else constrained(ka, na, kb, nb, d)
    N = na + nb
    var = (qa * (1 - qa) / na + qb * (1 - qb) / nb) * N / (N - 1)
    z = (ka / na - kb / nb - d) / math.sqrt(var)
    return 2 * stats.norm.sf(abs(z))


def success_row(sa, sb) -> dict:
    cond = {s: {(t["direction"], t["force_n"], t["duration_ms"]) for t in pushes(s)} for s in (sa, sb)}
    shared = cond[sa] & cond[sb]
    runs = {s: [t for t in pushes(s) if (t["direction"], t["force_n"], t["duration_ms"]) in shared] for s in (sa, sb)}
    ka, kb = (sum(not t["record"]["fell"] for t in runs[s]) for s in (sa, sb))
    na, nb = len(runs[sa]), len(runs[sb])
    est = ka / na - kb / nb

    def interval(level):
        f = lambda d: score_p(ka, na, kb, nb, d) - (1 - level)  # noqa: E731
        lo = -1.0 if f(-1 + 1e-9) >= 0 else optimize.brentq(f, -1 + 1e-9, est, xtol=1e-13)
        hi = 1.0 if f(1 - 1e-9) >= 0 else optimize.brentq(f, est, 1 - 1e-9, xtol=1e-13)
        return lo, hi

    return {"value_a": ka / na, "value_b": kb / nb, "estimate": est, "p_value": score_p(ka, na, kb, nb),
            "interval": interval, "n": (na, nb), "lower_is_better": False,
            "test": "score test of two proportions (two-sided)"}


# -- impulse tolerance: Firth on log impulse, maximised directly -----------------------------------


def design(groups):
    x = np.array([math.log(g[0] / 30.0) for g in groups])
    s = np.array([g[1] for g in groups], float)
    return np.column_stack([np.ones_like(x), x, s]), np.array([g[2] for g in groups], float), \
        np.array([g[3] for g in groups], float)


def penalised(beta, X, n, k) -> float:
    eta = X @ beta
    p = 1.0 / (1.0 + np.exp(-eta))
    info = (X * (n * p * (1 - p))[:, None]).T @ X
    return float(np.sum(k * eta - n * np.logaddexp(0.0, eta))) + 0.5 * float(np.linalg.slogdet(info)[1])


def maximise(X, n, k, ratio: float | None = None) -> tuple[np.ndarray, float]:
    """Maximise the penalised likelihood; with ``ratio``, c2 held at c1 log(ratio) (J50_a / J50_b fixed)."""
    full = (lambda v: v) if ratio is None else (lambda v: np.array([v[0], v[1], v[1] * math.log(ratio)]))
    start = np.zeros(3 if ratio is None else 2)
    res = optimize.minimize(lambda v: -penalised(full(v), X, n, k), start, method="BFGS", options={"gtol": 1e-10})
    res = optimize.minimize(lambda v: -penalised(full(v), X, n, k), res.x, method="Nelder-Mead",
                            options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 40_000})
    return full(res.x), -res.fun


def side_status(groups, s: int) -> tuple[str | None, float, float]:
    """(bound, value, value_high) of one side from its own trials pooled over impulse levels."""
    side = [g for g in groups if g[1] == s]
    J = np.array([g[0] for g in side])
    n, k = np.array([g[2] for g in side], float), np.array([g[3] for g in side], float)
    if k.sum() == n.sum():
        return "more_than", J.max(), math.nan
    if k.sum() == 0:
        return "less_than", J.min(), math.nan
    if len(side) < 3:
        return "none", math.nan, math.nan
    survived, fell = J[k > 0], J[k < n]
    if survived.max() <= fell.min():
        return "between", survived.max(), fell.min()
    import statsmodels.api as sm

    fit = sm.GLM(np.column_stack([k, n - k]), sm.add_constant(J), family=sm.families.Binomial()).fit()
    j50 = -fit.params[0] / fit.params[1]
    if j50 > J.max():
        return "more_than", J.max(), math.nan
    if j50 < J.min():
        return "less_than", J.min(), math.nan
    return None, j50, math.nan


def tolerance_row(direction: str, sa, sb) -> dict:
    groups = push_groups(direction, sa, sb)
    n = tuple(int(sum(g[2] for g in groups if g[1] == s)) for s in (0, 1))
    statuses = [side_status(groups, s) for s in (0, 1)]
    k_all, n_all = sum(g[3] for g in groups), sum(n)
    row = {"n": n, "lower_is_better": False, "test": "penalised likelihood-ratio test of the side term (1 df, Firth)"}
    bounds = [st[0] for st in statuses]
    same = {(g[0]): (g[2], g[3]) for g in groups if g[1] == 0} == {(g[0]): (g[2], g[3]) for g in groups if g[1] == 1}
    if k_all in (0, n_all):
        return {**row, "untestable": "no survival curve", "identical": same, "estimate": math.nan,
                "value_a": statuses[0][1], "value_b": statuses[1][1], "bound_a": bounds[0], "bound_b": bounds[1]}
    X, nn, kk = design(groups)
    beta, pl = maximise(X, nn, kk)
    _, pl0 = maximise(X, nn, kk, ratio=1.0)
    c0, c1, c2 = beta
    j50 = [30.0 * math.exp(-c0 / c1), 30.0 * math.exp(-(c0 + c2) / c1)]
    values = []
    for s, (bound, value, high) in enumerate(statuses):
        lo, hi = min(g[0] for g in groups if g[1] == s), max(g[0] for g in groups if g[1] == s)
        if bound is None:
            if lo <= j50[s] <= hi:
                values.append((None, j50[s], math.nan))
            else:
                values.append(("more_than", hi, math.nan) if j50[s] > hi else ("less_than", lo, math.nan))
        else:
            values.append((bound, value, high))
    (ba, va, ha), (bb, vb, hb) = values
    up_a = ba == "more_than" or (ba is None and bb == "less_than")
    up_b = bb == "more_than" or (bb is None and ba == "less_than")
    if ba is None and bb is None:
        effect_bound = None
    elif up_a and not up_b:
        effect_bound = "at_least"
    elif up_b and not up_a:
        effect_bound = "at_most"
    else:
        effect_bound = "between" if {ba, bb} <= {None, "between"} else "none"
    ratio = math.exp(c2 / c1)

    def statistic(r):
        return 2 * (pl - maximise(X, nn, kk, ratio=r)[1])

    def interval(level):
        if effect_bound == "none":
            return math.nan, math.nan
        q = stats.chi2.ppf(level, 1)
        f = lambda lr: statistic(math.exp(lr)) - q  # noqa: E731
        ends = []
        for way in (-1, 1):
            step, inner, end = 0.05, math.log(ratio), None
            while f(math.log(ratio) + way * step) <= 0:
                inner, step = math.log(ratio) + way * step, step * 2
                if abs(math.log(ratio) + way * step) > math.log(1000):   # the profile never rises enough:
                    end = math.inf if way > 0 else 0.0                    # unbounded on this side
                    break
            if end is None:
                outer = math.log(ratio) + way * step
                end = math.exp(optimize.brentq(f, min(inner, outer), max(inner, outer), xtol=1e-10))
            ends.append(end)
        lo, hi = ends
        return (lo, math.inf) if effect_bound == "at_least" else (0.0, hi) if effect_bound == "at_most" else (lo, hi)

    return {**row, "value_a": va, "value_b": vb, "bound_a": ba, "bound_b": bb, "value_a_high": ha,
            "value_b_high": hb, "effect_bound": effect_bound,
            "estimate": ratio if effect_bound is None else math.nan,
            "p_value": stats.chi2.sf(2 * (pl - pl0), 1), "interval": interval}


# -- the verdict, by hand ---------------------------------------------------------------------------


def expected_rows(sources, mass: float | None = None) -> dict:
    """(metric, group, a, b) -> the expected row: numbers, family, Holm, level, claim, better."""
    rows = {}
    for kind, sa, sb in pairs(sources):
        for d in ("+x", "-y"):
            rows["push_impulse_tolerance", d, label(sa), label(sb)] = {**tolerance_row(d, sa, sb), "kind": kind}
        rows["push_success", "all", label(sa), label(sb)] = {**success_row(sa, sb), "kind": kind}
        for metric in ("rotation_abs_error_deg", "rotation_median_abs_error_deg", "rotation_drift_m"):
            for group in ("1 s", "5 s"):
                r = continuous_row(metric, group, sa, sb)
                if r is not None:
                    rows[metric, group, label(sa), label(sb)] = {**r, "kind": kind}
        for metric in ("velocity_abs_error_m_s", "energy_j_per_m", "cost_of_transport"):
            r = with_mass(metric, sa, sb, mass)
            if r is not None:
                rows[metric, "all", label(sa), label(sb)] = {**r, "kind": kind}
    # the family: one row per concept (the cost of transport where there is one, else energy per metre)
    for key, r in rows.items():
        metric = key[0]
        testable = "untestable" not in r
        if metric == "rotation_median_abs_error_deg":
            r["in_family"] = False
        elif metric == "energy_j_per_m":
            r["in_family"] = testable and ("cost_of_transport",) + key[1:] not in rows
        else:
            r["in_family"] = testable
    for kind in ("controllers", "sim_vs_hardware"):
        fam = sorted(((r["p_value"], key) for key, r in rows.items() if r["kind"] == kind and r["in_family"]),
                     key=lambda pk: pk[0])
        m, running = len(fam), 0.0
        for i, (p, key) in enumerate(fam):
            running = max(running, (m - i) * p)
            rows[key]["holm"], rows[key]["level"] = min(1.0, running), 1 - ALPHA * p / running
    for key, r in rows.items():
        r.setdefault("holm", None)
        r.setdefault("level", 0.95)
        if "untestable" in r:
            r["claim"] = "identical" if r.get("identical") else "cannot_tell"
        elif r["in_family"] and r["holm"] < ALPHA:
            r["claim"] = "finding"
        elif r["p_value"] < ALPHA:
            r["claim"] = "suggestive"
        else:
            r["claim"] = "no_difference"
        if "untestable" not in r:
            if "interval" in r:
                r["ci"] = r["interval"](r["level"])
            else:   # the median: the exact test inverted
                xa, xb = samples(key[0], key[1], side_of(key[2])), samples(key[0], key[1], side_of(key[3]))
                r["ci"] = mw_interval(r["p_of"], xa, xb, r["level"])
        r["better"] = None
        if r["claim"] == "finding":
            null = 1.0 if key[0] == "push_impulse_tolerance" else 0.0
            lo, hi = r["ci"]
            a_higher = lo > null if not math.isnan(lo) else r["estimate"] > null
            r["better"] = (key[3] if a_higher else key[2]) if r["lower_is_better"] else (key[2] if a_higher else key[3])
    return rows


def side_of(text: str) -> tuple[str, str]:
    name, source = text[:-1].split(" (")
    return name, source


def with_mass(metric: str, sa, sb, mass: float | None) -> dict | None:
    if metric != "cost_of_transport" or mass is None:
        return continuous_row(metric, "all", sa, sb)
    xa, xb = ([w["w"] / ((w["mass"] or mass) * G * w["d"]) for w in walks(s)] for s in (sa, sb))
    row = welch(xa, xb)
    row.update(value_a=statistics.fmean(xa), value_b=statistics.fmean(xb), test="Welch's t-test (two-sided)",
               lower_is_better=True)
    return row


# -- the reports --------------------------------------------------------------------------------


def _report(tmp_path_factory, sources, **kw) -> tuple[dict, str]:
    tmp = tmp_path_factory.mktemp("golden_verdict")
    folders = [Path(shutil.copytree(FOLDERS[s], tmp / FOLDERS[s].name)) for s in sources]
    build_report(folders, tmp / "report", formats=(), **kw)
    text = (tmp / "report" / "summary.json").read_text(encoding="utf-8")
    return json.loads(text), text


REPORTS = {"hardware": (("hardware",), {}), "hardware_with_mass": (("hardware",), {"robot_mass_kg": MASS_KG}),
           "hardware_and_sim": (("hardware", "sim"), {})}


@pytest.fixture(scope="module", params=sorted(REPORTS))
def report(request, tmp_path_factory):
    sources, kw = REPORTS[request.param]
    summary, text = _report(tmp_path_factory, sources, **kw)
    return request.param, summary, text, expected_rows(sources, kw.get("robot_mass_kg"))


def test_the_rows_are_every_metric_group_and_pair_in_the_registry_order(report):
    _, summary, _, want = report
    keys = [(r["metric"], r["group"], r["a"], r["b"]) for r in summary["verdict"]]
    assert sorted(keys) == sorted(want) and len(set(keys)) == len(keys)
    order = [(METRICS.index(r["metric"]), r["kind"] != "controllers") for r in summary["verdict"]]
    assert order == sorted(order)


def _num(v):
    return math.nan if v is None else math.inf if v == "inf" else -math.inf if v == "-inf" else float(v)


def _close(got, want, tol) -> bool:
    got, want = _num(got), _num(want)
    if math.isnan(want) or math.isnan(got):
        return math.isnan(want) and math.isnan(got)
    if math.isinf(want) or math.isinf(got):
        return got == want
    return abs(got - want) <= tol * max(1.0, abs(want))


def test_every_number_family_level_claim_and_better_side(report):
    _, summary, _, want = report
    for r in summary["verdict"]:
        key = (r["metric"], r["group"], r["a"], r["b"])
        w = want[key]
        tol = 1e-6 if r["metric"] == "push_impulse_tolerance" else 1e-9
        assert (r["n_a"], r["n_b"]) == w["n"], key
        assert r["test"] == w["test"], key
        assert r["in_family"] == w["in_family"], key
        assert r["claim"] == w["claim"], (key, r["claim"], w["claim"])
        assert r["better"] == w["better"], key
        for f in ("value_a", "value_b"):
            assert _close(r[f], w[f], tol), (key, f, r[f], w[f])
        if w["claim"] in ("cannot_tell", "identical") and "untestable" in w:
            assert r["p_value"] is None and r["ci_low"] is None and r["reason"], key
            continue
        assert _close(r["estimate"], w["estimate"], tol), (key, r["estimate"], w["estimate"])
        assert _close(r["p_value"], w["p_value"], tol), (key, r["p_value"], w["p_value"])
        assert _close(r["p_value_holm"], w["holm"], tol), key
        assert _close(r["ci_level"], w["level"], 1e-12), key
        # the score interval's ends come from a numerical maximisation inside a root-finding here
        ci_tol = 1e-7 if r["metric"] == "push_success" else tol
        assert _close(r["ci_low"], w["ci"][0], ci_tol) and _close(r["ci_high"], w["ci"][1], ci_tol), (key, w["ci"])
        if r["metric"] == "push_impulse_tolerance":
            for f in ("bound_a", "bound_b", "effect_bound"):
                assert r[f] == w[f], (key, f, r[f], w[f])


def test_every_statement_says_its_claim_and_numbers(report):
    _, summary, _, want = report
    for r in summary["verdict"]:
        w = want[(r["metric"], r["group"], r["a"], r["b"])]
        s = r["statement"]
        start = {"finding": None, "suggestive": "suggestive only, not a finding: ",
                 "no_difference": "no detectable difference in ", "cannot_tell": "cannot tell ",
                 "identical": "identical outcomes in "}[w["claim"]]
        if start:
            assert s.startswith(start), s
        if w["claim"] == "finding":
            winner = w["better"].rsplit(" (", 1)[0] if w["kind"] == "controllers" else w["better"]
            assert s.startswith(winner + " "), s
            assert "Holm p" in s
        bounded = "ci" in w and all(math.isfinite(v) for v in w["ci"])
        if w["claim"] in ("finding", "no_difference", "suggestive") and r["metric"] != "push_impulse_tolerance":
            pct = f"{100 * w['level']:.3g} % CI"
            assert (pct in s) == bounded, (s, pct)
            if not bounded:
                assert "unbounded" in s, s
        if r["metric"] == "push_impulse_tolerance" and w["claim"] not in ("cannot_tell", "identical"):
            for side in ("a", "b"):
                if w[f"bound_{side}"] == "more_than":
                    assert f"more than {w[f'value_{side}']:.3g}" in s, s


def test_undefined_numbers_are_null_in_the_file_never_nan(report):
    _, _, text, _ = report
    assert "NaN" not in text and "Infinity" not in text


# -- the same by hand, once ---------------------------------------------------------------------


def test_welch_by_hand_on_the_one_second_rotations():
    """|error| a: 2.5, 1.5 and b: 8, 6 deg; drift a: 0, 0.02 and b: 0.10, 0.12 m."""
    w = welch([2.5, 1.5], [8.0, 6.0])
    # d = 2 - 7 = -5, s^2 = 0.5 and 2, se^2 = 0.25 + 1 = 1.25, df = 1.25^2 / (0.0625 + 1)
    assert abs(w["estimate"] + 5.0) < 1e-12 and abs(w["df"] - 1.5625 / 1.0625) < 1e-12
    lo, hi = w["interval"](0.95)
    assert abs((hi - lo) - 2 * stats.t.ppf(0.975, 1.5625 / 1.0625) * math.sqrt(1.25)) < 1e-9
    assert samples("rotation_abs_error_deg", "1 s", HW_A) == [2.5, 1.5]


def test_velocity_error_is_the_distance_from_the_command():
    """Hardware a walks 9.6, 9.9, 10.2 m in 10 s: |errors| 0.04, 0.01, 0.02 m/s."""
    assert [round(v, 12) for v in samples("velocity_abs_error_m_s", "all", HW_A)] == [0.04, 0.01, 0.02]


def test_push_success_score_test_by_hand():
    want = success_row(HW_A, HW_B)
    assert want["n"] == (14, 10) and (want["value_a"], want["value_b"]) == (11 / 14, 5 / 10)
    # with no difference the constrained proportions are the pooled one, 16 / 24
    z = (11 / 14 - 5 / 10) / math.sqrt((2 / 3) * (1 / 3) * (1 / 14 + 1 / 10) * 24 / 23)
    assert abs(want["p_value"] - 2 * stats.norm.sf(z)) < 1e-12
