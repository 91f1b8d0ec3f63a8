"""The golden campaign folders reported; every verdict row against values computed here.

:func:`sawbench.report.build_report` runs on copies of ``tests/golden/campaign/`` (hardware)
and ``tests/golden/sim_campaign/`` (its simulated counterpart), both made by
``make_golden.py``, and each row of ``summary.json``'s ``verdict`` is compared with numbers
worked out in this file without sawbench's code. The outcomes are read from each folder's
``schedule.csv`` and ``store.sqlite`` with ``csv`` and ``sqlite3`` (latest version of each
trial), then

- push success: counts by hand over the conditions both sides ran, Newcombe's hybrid
  score interval (his method 10) from the Wilson interval written out, Fisher's exact test
  from the hypergeometric probabilities;
- rotation |error| and drift, velocity, J/m and cost of transport: Welch's difference, its
  interval and test from the closed form, Welch-Satterthwaite degrees of freedom by hand
  (scipy only for the t distribution); velocity on each trial's distance from the command
  on the side of its mean, "better" = closer to it (docs/summary-json.md);
- impulse tolerance per direction: the binomial log-likelihood of the grouped trials
  (impulse x side) maximised with ``scipy.optimize.minimize`` in this file's own
  parametrisation (impulse centred at 30 N·s, per 10 N·s); where a linear program finds
  the data separated (no finite maximum-likelihood estimate), Firth's penalised likelihood
  l + 1/2 log det I instead. From the fit: the J50s and J90s, their ratio with the
  delta-method interval on its log, the (penalised) likelihood-ratio test of the side term
  (the side term held at 0 under the full model's penalty), the slope check and Fieller's
  condition for a bounded interval, which decide the row's ``reason``;
- Holm: the step-down adjustment written out, per family (controller pairs; hardware
  against simulation).

Closed forms agree to 1e-9, optimised fits to 1e-6 (relative above 1). Each ``statement``
is parsed and its numbers are checked against the values here at the precision printed.

Three reports: the hardware folder alone; the same with ``robot_mass_kg`` (hardware records
carry no mass, so the cost of transport needs it); and both folders together, which adds
the simulated controller pair (a direction with no fall at all: no tolerance to compare)
and the hardware-against-simulation rows (simulated records carry the robot mass, the
hardware ones do not: no cost of transport there).
"""
from __future__ import annotations

import csv
import json
import math
import re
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
METRICS = ["push_impulse_tolerance", "push_success", "rotation_abs_error_deg", "rotation_drift_m",
           "velocity_m_s", "energy_j_per_m", "cost_of_transport"]
LOWER_IS_BETTER = {"rotation_abs_error_deg": ("|angular error|", "deg"), "rotation_drift_m": ("drift", "m"),
                   "energy_j_per_m": ("energy per metre", "J/m"), "cost_of_transport": ("cost of transport", "")}
DIRECTION_WORDS = {"+x": "forward (+x)", "-y": "sideways (-y)"}
HOLM_NOTE = "no p-value, so no Holm-adjusted p-value"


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


def expected_keys(sources) -> list[tuple[str, str, str, str]]:
    groups = {"push_impulse_tolerance": ["+x", "-y"], "push_success": ["all"],
              "rotation_abs_error_deg": ["1 s", "5 s"], "rotation_drift_m": ["1 s", "5 s"],
              "velocity_m_s": ["all"], "energy_j_per_m": ["all"], "cost_of_transport": ["all"]}
    return [(m, g, label(a), label(b)) for m in METRICS for g in groups[m] for _, a, b in pairs(sources)]


def expected_row(metric: str, group: str, kind: str, sa, sb) -> dict:
    """The row as computed here: numbers, ``better`` and what the statement and reason must say."""
    if metric == "push_impulse_tolerance":
        return tolerance_row(group, kind, sa, sb)
    if metric == "push_success":
        return success_row(sa, sb)
    return continuous_row(metric, group, sa, sb)


# -- Welch, closed form -----------------------------------------------------------------------


def welch(x: list[float], y: list[float]) -> dict:
    """Difference of means, its 95 % interval and the two-sided p-value, Welch-Satterthwaite df."""
    nx, ny = len(x), len(y)
    mx, my = sum(x) / nx, sum(y) / ny
    if nx < 2 or ny < 2:
        return {"estimate": mx - my, "ci_low": None, "ci_high": None, "p_value": None, "df": None}
    vx = sum((v - mx) ** 2 for v in x) / (nx - 1)
    vy = sum((v - my) ** 2 for v in y) / (ny - 1)
    se2 = vx / nx + vy / ny
    df = se2 ** 2 / ((vx / nx) ** 2 / (nx - 1) + (vy / ny) ** 2 / (ny - 1))
    d, se = mx - my, math.sqrt(se2)
    q = stats.t.ppf(0.975, df)
    return {"estimate": d, "ci_low": d - q * se, "ci_high": d + q * se,
            "p_value": 2 * stats.t.sf(abs(d / se), df), "df": df}


def continuous_row(metric: str, group: str, sa, sb) -> dict:
    if metric.startswith("rotation"):
        field, f = ("angle_error_deg", abs) if metric == "rotation_abs_error_deg" else ("drift_m", lambda v: v)
        xa, xb = ([f(v) for v in rotation_values(s, group.removesuffix(" s"), field)] for s in (sa, sb))
    elif metric == "velocity_m_s":
        xa, xb = ([w["d"] / w["t"] for w in walks(s)] for s in (sa, sb))
    elif metric == "energy_j_per_m":
        xa, xb = ([w["w"] / w["d"] for w in walks(s)] for s in (sa, sb))
    else:
        xa, xb = ([w["w"] / (w["mass"] * G * w["d"]) for w in walks(s) if w["mass"]] for s in (sa, sb))
        if not xa or not xb:   # a side without a mass has no value; the other keeps its mean
            return {"undefined": "robot mass unknown for a side: no cost of transport", "n": (len(xa), len(xb)),
                    "value_a": statistics.fmean(xa) if xa else None, "value_b": statistics.fmean(xb) if xb else None}
    row = {"value_a": statistics.fmean(xa), "value_b": statistics.fmean(xb), "n": (len(xa), len(xb))}
    if metric == "velocity_m_s":
        (cmd,) = {w["cmd"] for s in (sa, sb) for w in walks(s)}
        # each trial's distance from the command, on the side where its own side's mean lies
        sign = [1.0 if statistics.fmean(x) >= cmd else -1.0 for x in (xa, xb)]
        row["cmd"] = cmd
        xa, xb = [sign[0] * (v - cmd) for v in xa], [sign[1] * (v - cmd) for v in xb]
    w = welch(xa, xb)
    row.update({k: w[k] for k in ("estimate", "ci_low", "ci_high", "p_value")})
    # lower (error, drift, energy, distance from the command) is better
    row["better"] = None if w["ci_low"] is None else sa if w["ci_high"] < 0 else sb if w["ci_low"] > 0 else None
    row["test"] = "Welch's t-test (two-sided)"
    return row


# -- push success: Newcombe and Fisher ---------------------------------------------------------


def wilson(k: int, n: int) -> tuple[float, float]:
    p = k / n
    centre = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    half = Z / (1 + Z * Z / n) * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return centre - half, centre + half


def newcombe(ka: int, na: int, kb: int, nb: int) -> tuple[float, float, float]:
    """Newcombe's method 10: the difference, its limits from the two Wilson intervals."""
    pa, pb = ka / na, kb / nb
    (la, ua), (lb, ub) = wilson(ka, na), wilson(kb, nb)
    d = pa - pb
    return d, d - math.sqrt((pa - la) ** 2 + (ub - pb) ** 2), d + math.sqrt((ua - pa) ** 2 + (pb - lb) ** 2)


def fisher_two_sided(ka: int, na: int, kb: int, nb: int) -> float:
    """Sum of the hypergeometric probabilities of the tables no more likely than the observed one."""
    k, n = ka + kb, na + nb

    def prob(x):
        return math.comb(k, x) * math.comb(n - k, na - x) / math.comb(n, na)

    observed = prob(ka)
    return sum(prob(x) for x in range(max(0, na - (n - k)), min(k, na) + 1) if prob(x) <= observed * (1 + 1e-9))


def success_row(sa, sb) -> dict:
    cond = {s: {(t["direction"], t["force_n"], t["duration_ms"]) for t in pushes(s)} for s in (sa, sb)}
    shared = cond[sa] & cond[sb]
    runs = {s: [t for t in pushes(s) if (t["direction"], t["force_n"], t["duration_ms"]) in shared] for s in (sa, sb)}
    ka, kb = (sum(not t["record"]["fell"] for t in runs[s]) for s in (sa, sb))
    na, nb = len(runs[sa]), len(runs[sb])
    d, low, high = newcombe(ka, na, kb, nb)
    return {"value_a": ka / na, "value_b": kb / nb, "estimate": d, "ci_low": low, "ci_high": high,
            "p_value": fisher_two_sided(ka, na, kb, nb), "n": (na, nb), "conditions": len(shared),
            "better": sa if low > 0 else sb if high < 0 else None, "test": "Fisher's exact test (two-sided)"}


# -- impulse tolerance: the binomial likelihood maximised directly ------------------------------

CENTRE, SCALE = 30.0, 10.0     # this file's impulse parametrisation: (J - 30 N·s) / 10 N·s


def design(groups, interaction: bool = False):
    J = np.array([g[0] for g in groups])
    s = np.array([g[1] for g in groups], float)
    u = (J - CENTRE) / SCALE
    cols = [np.ones_like(u), u, s] + ([u * s] if interaction else [])
    return np.column_stack(cols), np.array([g[2] for g in groups], float), np.array([g[3] for g in groups], float)


def information(beta, X, n) -> np.ndarray:
    p = 1.0 / (1.0 + np.exp(-(X @ beta)))
    return (X * (n * p * (1 - p))[:, None]).T @ X


def loglik(beta, X, n, k, firth: bool) -> tuple[float, np.ndarray]:
    """Binomial log-likelihood (plus 1/2 log det I for Firth) and its gradient."""
    eta = X @ beta
    p = 1.0 / (1.0 + np.exp(-eta))
    ll = float(np.sum(k * eta - n * np.logaddexp(0.0, eta)))
    grad = X.T @ (k - n * p)
    if firth:
        info = information(beta, X, n)
        ll += 0.5 * float(np.linalg.slogdet(info)[1])
        # d/db 1/2 log det I = sum_i h_i (1/2 - p_i) x_i, h_i the leverages n p (1-p) x' I^-1 x
        h = n * p * (1 - p) * np.einsum("ij,jk,ik->i", X, np.linalg.inv(info), X)
        grad = grad + X.T @ (h * (0.5 - p))
    return ll, grad


def maximise(X, n, k, firth: bool, fixed_zero: int | None = None) -> tuple[np.ndarray, float]:
    """Maximise :func:`loglik` over beta (one coefficient held at 0 if ``fixed_zero``)."""
    free = [i for i in range(X.shape[1]) if i != fixed_zero]

    def negative(b):
        beta = np.zeros(X.shape[1])
        beta[free] = b
        ll, grad = loglik(beta, X, n, k, firth)
        return -ll, -grad[free]

    res = optimize.minimize(negative, np.zeros(len(free)), jac=True, method="BFGS",
                            options={"gtol": 1e-11, "maxiter": 10_000})
    assert np.abs(res.jac).max() < 1e-7, res       # a stationary point: the maximum (concave)
    beta = np.zeros(X.shape[1])
    beta[free] = res.x
    return beta, -res.fun


def separated(X, n, k) -> bool:
    """Quasi-complete separation: some b != 0 with x.b >= 0 at every survival and <= 0 at every fall.

    Linear program: maximise the sum of the signed x.b over such b in the box [-1, 1];
    the data are separated exactly when the maximum is above 0.
    """
    rows = [X[i] for i in range(len(n)) if k[i] > 0] + [-X[i] for i in range(len(n)) if n[i] - k[i] > 0]
    A = np.array(rows)
    res = optimize.linprog(-A.sum(axis=0), A_ub=-A, b_ub=np.zeros(len(A)), bounds=[(-1, 1)] * X.shape[1],
                           method="highs")
    assert res.status == 0, res
    return -res.fun > 1e-9


def test_the_gradient_of_the_penalised_likelihood_is_right():
    X, n, k = design(push_groups("-y", HW_A, HW_B))
    beta = np.array([0.3, -1.1, -0.7])
    err = optimize.check_grad(lambda b: loglik(b, X, n, k, True)[0], lambda b: loglik(b, X, n, k, True)[1], beta)
    assert err < 1e-6


def test_the_separation_check():
    """-y on hardware: a survives 30 N·s once and falls once, b the same at 15.8; the plane through
    both ties (30 - J for a, 15.8 - J for b) splits every survival from every fall. +x: b's fall
    at 30 N·s below its survival at 42.8 leaves no such plane."""
    for direction, expected in (("-y", True), ("+x", False)):
        groups = push_groups(direction, HW_A, HW_B)
        X, n, k = design(groups)
        assert separated(X, n, k) is expected
        eta = [(30.0 - J) * (1 - s) + (15.8 - J) * s for J, s, _, _ in groups]
        splits = all((kk == 0 or e >= 0) and (nn == kk or e <= 0) for e, (_, _, nn, kk) in zip(eta, groups))
        assert splits is expected


def fieller(p: float, alpha: float, beta: float, cov2) -> tuple[float, float] | None:
    """Fieller's 95 % interval for u_p = (logit p - alpha) / beta; None when it is unbounded."""
    c = alpha - math.log(p / (1 - p))
    a = beta * beta - Z * Z * cov2[1][1]
    if a <= 0:
        return None
    bq = 2 * (c * beta - Z * Z * cov2[0][1])
    cq = c * c - Z * Z * cov2[0][0]
    r = math.sqrt(bq * bq - 4 * a * cq)
    return tuple(sorted(((-bq - r) / (2 * a), (-bq + r) / (2 * a))))


def bracket(name: str, groups, s: int) -> str:
    """What the row says of a side that never fell or always fell in the tested range."""
    side = [g for g in groups if g[1] == s]
    n, k = sum(g[2] for g in side), sum(g[3] for g in side)
    rng = f"{min(g[0] for g in side):g}-{max(g[0] for g in side):g} N·s"
    if k == n:
        return (f"{name} did not fall at any tested impulse ({rng}): its J50 lies above the tested range and is "
                "the model's extrapolation")
    if k == 0:
        return f"{name} fell at every tested impulse ({rng}): its J50 lies below the tested range and is the model's " \
               "extrapolation"
    return ""


def tolerance_row(direction: str, kind: str, sa, sb) -> dict:
    groups = push_groups(direction, sa, sb)
    names = (sa[0], sb[0]) if kind == "controllers" else (sa[1], sb[1])
    brackets = [bracket(names[s], groups, s) for s in (0, 1)]
    n = tuple(sum(g[2] for g in groups if g[1] == s) for s in (0, 1))
    k_all, n_all = sum(g[3] for g in groups), sum(n)
    if k_all in (0, n_all):
        why = ("no push was survived" if k_all == 0 else "no fall in either side") + ": no survival curve to compare"
        return {"undefined": "; ".join(filter(None, [why, *brackets])), "n": n, "value_a": None, "value_b": None}
    X, nn, kk = design(groups)
    firth = separated(X, nn, kk)
    beta, ll = maximise(X, nn, kk, firth)
    _, ll0 = maximise(X, nn, kk, firth, fixed_zero=2)       # side term 0, under the full model's penalty
    cov = np.linalg.inv(information(beta, X, nn))            # inverse Fisher information at the estimate
    b0, b1, g = beta
    assert b1 < 0                                            # survival falls with impulse
    # the common-slope check: separate slopes, tested when estimable (always under Firth)
    Xi, _, _ = design(groups, interaction=True)
    interaction_p = math.nan
    if firth or not separated(Xi, nn, kk):
        _, lli = maximise(Xi, nn, kk, firth)
        _, lli0 = maximise(Xi, nn, kk, firth, fixed_zero=3)
        interaction_p = stats.chi2.sf(2 * (lli - lli0), 1)
    assert not interaction_p < 0.05                          # no "slopes differ" note in these data
    row = {"n": n, "firth": firth, "p_value": stats.chi2.sf(2 * (ll - ll0), 1), "interaction_p": interaction_p}
    notes, j50, grads = [], {}, {}
    for s, A in ((0, np.array([1.0, 0.0, 0.0])), (1, np.array([1.0, 0.0, 1.0]))):
        name, side = names[s], [gg for gg in groups if gg[1] == s]
        alpha = float(A @ beta)                               # the side's intercept; its slope is b1
        M = np.vstack([A, [0.0, 1.0, 0.0]])
        cov2 = M @ cov @ M.T
        side_notes = [brackets[s]] if brackets[s] else []
        for p in (0.5, 0.9):
            u = (math.log(p / (1 - p)) - alpha) / b1
            jp = CENTRE + SCALE * u
            if p == 0.5:
                j50[s] = jp
                grads[s] = np.array([-SCALE / b1, -SCALE * u / b1, -SCALE / b1 * A[2]]) / jp   # d log J50 / d beta
            if jp <= 0:
                side_notes.append((f"{name}: fitted J{round(p * 100)} is below zero impulse (", jp,
                                   " N·s): not given"))
                continue
            ci = fieller(p, alpha, b1, cov2)
            if ci is None:
                side_notes.append({"side": name, "label": f"J{round(p * 100)}"})   # said once for the pair, below
            elif CENTRE + SCALE * ci[0] < 0:
                side_notes.append(f"{name}: J{round(p * 100)} interval lower bound clipped to 0 N·s")
        assert j50[s] > 0
        lo, hi = min(gg[0] for gg in side), max(gg[0] for gg in side)
        if not brackets[s] and not lo <= j50[s] <= hi:
            side_notes.append(f"{name}: J50 extrapolated beyond the tested impulses ({lo:g}-{hi:g} N·s)")
        notes += side_notes
    # the unbounded intervals of both sides in one phrase per set of labels, where the first was
    unbounded = {}
    for n in notes:
        if isinstance(n, dict):
            unbounded.setdefault(n["side"], []).append(n["label"])
    by_labels = {}
    for name, labels in unbounded.items():
        by_labels.setdefault(tuple(labels), []).append(name)
    first = next((i for i, n in enumerate(notes) if isinstance(n, dict)), len(notes))
    notes = [n for n in notes if not isinstance(n, dict)]
    notes[first:first] = [f"{' and '.join(labels)} Fieller interval{'s' if len(labels) > 1 else ''} unbounded for "
                          f"{' and '.join(names)} (slope not clearly below zero)"
                          for labels, names in by_labels.items()]
    ratio = j50[0] / j50[1]
    d = grads[0] - grads[1]
    se = math.sqrt(d @ cov @ d)
    row.update(value_a=j50[0], value_b=j50[1], estimate=ratio, ci_low=ratio * math.exp(-Z * se),
               ci_high=ratio * math.exp(Z * se), notes=notes)
    row["better"] = sa if row["ci_low"] > 1 else sb if row["ci_high"] < 1 else None
    row["test"] = ("penalised likelihood-ratio test of the side term (1 df, Firth)" if firth
                   else "likelihood-ratio test of the side term (1 df)")
    return row


def reason_matches(reason: str, notes: list) -> bool:
    """The row's reason is the notes joined; a note (head, number, tail) prints the number with 3 digits."""
    parts = reason.split("; ")
    if len(parts) != len(notes):
        return False
    for part, note in zip(parts, notes):
        if isinstance(note, str):
            if part != note:
                return False
        else:
            head, value, tail = note
            if not (part.startswith(head) and part.endswith(tail)
                    and shown(part[len(head):len(part) - len(tail)], value, 3)):
                return False
    return True


# -- statements -------------------------------------------------------------------------------


def holm_tail(m: re.Match, group: int, better, holm: float | None) -> None:
    """The "not significant after Holm" tail appears exactly when a better side has Holm p >= 0.05."""
    assert (m[group] is not None) == (better is not None and holm is not None and holm >= 0.05), m[0]
    if m[group]:
        assert p_shown(m[group + 1], holm)


TAIL = r"(; not significant after Holm's adjustment \(Holm p (.+)\))?"


def check_statement(row: dict, want: dict, holm: float | None, kind: str) -> None:
    s, metric = row["statement"], row["metric"]

    def name(side):
        return side[0] if kind == "controllers" else label(side)

    if "undefined" in want:
        return
    better = want["better"]
    if better is not None:
        win_is_a = label(better) == row["a"]
        win, lose = (want["a"], want["b"]) if win_is_a else (want["b"], want["a"])
        vw, vl = (want["value_a"], want["value_b"]) if win_is_a else (want["value_b"], want["value_a"])
    if metric == "push_impulse_tolerance":
        assert better is None      # no golden direction shows a detectable difference
        m = re.fullmatch(rf"no detectable difference in {re.escape(DIRECTION_WORDS[row['group']])} impulse "
                         r"tolerance \(J50 (\S+) vs (\S+) N·s, ratio (\S+)-(\S+), likelihood-ratio p (.+)\)", s)
        assert m, s
        assert shown(m[1], want["value_a"], 3) and shown(m[2], want["value_b"], 3)
        assert shown(m[3], want["ci_low"], 2) and shown(m[4], want["ci_high"], 2) and p_shown(m[5], want["p_value"])
        return
    if metric == "velocity_m_s":
        if better is None:
            m = re.fullmatch(r"no detectable difference in velocity \((\S+) vs (\S+) m/s; distance from the 1 m/s "
                             r"command differs by (\S+) m/s, (\S+) to (\S+), Welch p (.+)\)", s)
            assert m, s
            assert shown(m[1], want["value_a"], 3) and shown(m[2], want["value_b"], 3)
            assert shown(m[3], want["estimate"], 2) and shown(m[4], want["ci_low"], 2)
            assert shown(m[5], want["ci_high"], 2) and p_shown(m[6], want["p_value"])
            return
        m = re.fullmatch(rf"{re.escape(name(win))} walks closer to the 1 m/s command than {re.escape(name(lose))} "
                         rf"\((\S+) vs (\S+) m/s; (\S+) m/s closer, (\S+) to (\S+), Welch p (.+?){TAIL}\)", s)
        assert m, s
        f = -1.0 if win_is_a else 1.0                 # amount closer = f * (e_a - e_b)
        lo, hi = sorted((f * want["ci_low"], f * want["ci_high"]))
        assert shown(m[1], vw, 3) and shown(m[2], vl, 3) and shown(m[3], f * want["estimate"], 2)
        assert shown(m[4], lo, 2) and shown(m[5], hi, 2) and p_shown(m[6], want["p_value"])
        holm_tail(m, 7, better, holm)
        return
    if metric == "push_success":
        what, unit, test = "push success", "", "Fisher"
    else:
        (what, unit), test = LOWER_IS_BETTER[metric], "Welch"
        what += "" if row["group"] == "all" else f" ({row['group']})"
    u = re.escape(f" {unit}" if unit else "")
    if want["ci_low"] is None:
        m = re.fullmatch(rf"no detectable difference in {re.escape(what)} \(difference (\S+){u}, interval undefined, "
                         rf"{test} p undefined\)", s)
        assert m and shown(m[1], want["estimate"], 2), s
        return
    if better is None:
        m = re.fullmatch(rf"no detectable difference in {re.escape(what)} \(difference (\S+){u}, (\S+) to (\S+), "
                         rf"{test} p (.+)\)", s)
        assert m, s
        assert shown(m[1], want["estimate"], 2) and shown(m[2], want["ci_low"], 2) and shown(m[3], want["ci_high"], 2)
        assert p_shown(m[4], want["p_value"])
        return
    if metric == "push_success":
        m = re.fullmatch(rf"{re.escape(name(win))} survives more pushes than {re.escape(name(lose))} \(success (\S+) "
                         rf"vs (\S+) over the conditions both ran, (\S+) higher, (\S+) to (\S+), Fisher p (.+?){TAIL}\)",
                         s)
        f = 1.0 if win_is_a else -1.0                 # amount higher = f * (a - b)
    else:
        m = re.fullmatch(rf"{re.escape(name(win))} has lower {re.escape(what)} than {re.escape(name(lose))} "
                         rf"\((\S+) vs (\S+){u}, (\S+){u} lower, (\S+) to (\S+), Welch p (.+?){TAIL}\)", s)
        f = -1.0 if win_is_a else 1.0                 # amount lower = f * (a - b)
    assert m, s
    lo, hi = sorted((f * want["ci_low"], f * want["ci_high"]))
    assert shown(m[1], vw, 3) and shown(m[2], vl, 3) and shown(m[3], f * want["estimate"], 2)
    assert shown(m[4], lo, 2) and shown(m[5], hi, 2) and p_shown(m[6], want["p_value"])
    holm_tail(m, 7, better, holm)


# -- Holm --------------------------------------------------------------------------------------


def holm_by_hand(ps: dict) -> dict:
    """Holm's step-down over the finite p-values: sort, (m - i) p_(i), running maximum, capped at 1."""
    finite = sorted(((p, key) for key, p in ps.items() if p is not None), key=lambda pk: pk[0])
    m = len(finite)
    out, running = {}, 0.0
    for i, (p, key) in enumerate(finite):
        running = max(running, min(1.0, (m - i) * p))
        out[key] = running
    return out


def expected_verdict(sources) -> dict:
    """(metric, group, a, b) -> the expected row, with its Holm-adjusted p-value per family."""
    rows = {}
    for metric, group, la, lb in expected_keys(sources):
        kind, sa, sb = next(p for p in pairs(sources) if (label(p[1]), label(p[2])) == (la, lb))
        want = expected_row(metric, group, kind, sa, sb)
        want.update(kind=kind, a=sa, b=sb)
        rows[metric, group, la, lb] = want
    for kind in ("controllers", "sim_vs_hardware"):
        adjusted = holm_by_hand({key: w.get("p_value") for key, w in rows.items() if w["kind"] == kind})
        for key, p in adjusted.items():
            rows[key]["holm"] = p
    return rows


# -- the reports --------------------------------------------------------------------------------


def _report(tmp_path_factory, sources, **kw) -> tuple[dict, str]:
    tmp = tmp_path_factory.mktemp("golden_verdict")
    # opening a store writes next to it: report on copies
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
    want = expected_verdict(sources)
    if "robot_mass_kg" in kw:      # the given mass applies to every walk without a recorded one
        for key, w in want.items():
            if key[0] == "cost_of_transport":
                w.clear()
                w.update(expected_with_mass(), kind="controllers", a=HW_A, b=HW_B)
        adjusted = holm_by_hand({key: w.get("p_value") for key, w in want.items()})
        for key, w in want.items():
            w["holm"] = adjusted.get(key)
    return request.param, summary, text, want


def expected_with_mass() -> dict:
    xa, xb = ([w["w"] / (MASS_KG * G * w["d"]) for w in walks(s)] for s in (HW_A, HW_B))
    w = welch(xa, xb)
    return {"value_a": statistics.fmean(xa), "value_b": statistics.fmean(xb), "n": (len(xa), len(xb)),
            "better": HW_A if w["ci_high"] < 0 else HW_B if w["ci_low"] > 0 else None,
            "test": "Welch's t-test (two-sided)", **{k: w[k] for k in ("estimate", "ci_low", "ci_high", "p_value")}}


def test_the_rows_are_every_metric_group_and_pair_in_the_documented_order(report):
    _, summary, _, want = report
    rows = summary["verdict"]
    keys = [(r["metric"], r["group"], r["a"], r["b"]) for r in rows]
    assert sorted(keys) == sorted(want) and len(set(keys)) == len(keys)
    # ordered by metric, controller pairs before hardware against simulation within a metric
    order = [(METRICS.index(r["metric"]), r["kind"] != "controllers") for r in rows]
    assert order == sorted(order)
    assert all(r["kind"] == want[k]["kind"] for r, k in zip(rows, keys))


def test_every_number_of_every_row(report):
    _, summary, _, want = report
    for r in summary["verdict"]:
        key = (r["metric"], r["group"], r["a"], r["b"])
        w = want[key]
        assert (r["n_a"], r["n_b"]) == w["n"], key
        if "undefined" in w:
            for f in ("estimate", "ci_low", "ci_high", "p_value", "p_value_holm", "better"):
                assert r[f] is None, (key, f)
            for f in ("value_a", "value_b"):
                assert r[f] is None if w[f] is None else close(r[f], w[f]), (key, f)
            continue
        for f in ("value_a", "value_b", "estimate", "ci_low", "ci_high", "p_value"):
            tol = 1e-6 if r["metric"] == "push_impulse_tolerance" else 1e-9
            if w[f] is None:
                assert r[f] is None, (key, f)
            else:
                assert close(r[f], w[f], tol), (key, f, r[f], w[f])
        assert r["better"] == (label(w["better"]) if w["better"] else None), key
        assert r["test"] == w["test"], key


def test_holm_adjusted_p_values_per_family(report):
    _, summary, _, want = report
    for r in summary["verdict"]:
        key = (r["metric"], r["group"], r["a"], r["b"])
        if want[key].get("holm") is None:
            assert r["p_value_holm"] is None and r["reason"].endswith(HOLM_NOTE), key
        else:
            assert close(r["p_value_holm"], want[key]["holm"]), key


def test_every_statement(report):
    _, summary, _, want = report
    for r in summary["verdict"]:
        key = (r["metric"], r["group"], r["a"], r["b"])
        check_statement(r, want[key], want[key].get("holm"), want[key]["kind"])


def test_reasons(report):
    _, summary, _, want = report
    for r in summary["verdict"]:
        key = (r["metric"], r["group"], r["a"], r["b"])
        w = want[key]
        holm_note = [HOLM_NOTE] if w.get("holm") is None else []
        if r["metric"] == "push_impulse_tolerance":
            if "undefined" in w:
                assert r["reason"] == "; ".join([w["undefined"], *holm_note]), key
                assert r["statement"] == (f"impulse tolerance {DIRECTION_WORDS[r['group']]}: no J50 ratio "
                                          f"({r['reason']}; likelihood-ratio p undefined)"), key
            else:
                assert reason_matches(r["reason"], w["notes"] + holm_note), (key, r["reason"], w["notes"])
        elif "undefined" in w:
            assert r["reason"].startswith(w["undefined"]) and r["reason"].endswith(HOLM_NOTE), key
            assert r["statement"] == f"{LOWER_IS_BETTER[r['metric']][0]} (all): no comparison ({r['reason']})", key
        elif w["ci_low"] is None:
            assert r["reason"] == ("fewer than 2 trials in a group: no interval; fewer than 2 trials in a group; "
                                   + HOLM_NOTE), key
        else:
            assert r["reason"] is None, key


def test_undefined_numbers_are_null_in_the_file_never_nan(report):
    _, _, text, _ = report
    assert "NaN" not in text and "Infinity" not in text


def test_the_push_fits_are_firth_exactly_where_the_data_are_separated(report):
    _, summary, _, want = report
    for r in summary["verdict"]:
        w = want[r["metric"], r["group"], r["a"], r["b"]]
        if r["metric"] == "push_impulse_tolerance" and "undefined" not in w:
            assert ("Firth penalised likelihood (firthmodels) (separation)" in r["method"]) == w["firth"]
            assert ("maximum likelihood (IRLS" in r["method"]) == (not w["firth"])


# -- the same by hand, once, for the hardware pair -------------------------------------------------


def test_welch_by_hand_on_the_one_second_rotations():
    """|error| a: 2.5, 1.5 and b: 8, 6 deg; drift a: 0, 0.02 and b: 0.10, 0.12 m."""
    # |error|: d = 2 - 7 = -5, s^2 = 0.5 and 2, se^2 = 0.25 + 1 = 1.25, df = 1.25^2 / (0.0625 + 1)
    w = welch([abs(v) for v in rotation_values(HW_A, "1", "angle_error_deg")],
              [abs(v) for v in rotation_values(HW_B, "1", "angle_error_deg")])
    assert close(w["estimate"], -5.0) and close(w["df"], 1.5625 / 1.0625)
    assert close(w["ci_high"] - w["ci_low"], 2 * stats.t.ppf(0.975, 1.5625 / 1.0625) * math.sqrt(1.25))
    # drift: d = 0.01 - 0.11 = -0.1, s^2 = 0.0002 both, se^2 = 0.0002, df = 2 (equal n and variances)
    w = welch(rotation_values(HW_A, "1", "drift_m"), rotation_values(HW_B, "1", "drift_m"))
    assert close(w["estimate"], -0.1) and close(w["df"], 2.0)
    assert close(w["ci_high"], -0.1 + stats.t.ppf(0.975, 2) * math.sqrt(0.0002)) and w["ci_high"] < 0


def test_velocity_better_is_closer_to_the_command():
    """Hardware: both walk slower than 1 m/s, a by 0.01, b by 0.175. Simulation: a 0.0117 too fast,
    b 0.04 too slow, so a is the closer although b's velocity is not lower than a's by that much."""
    want = continuous_row("velocity_m_s", "all", HW_A, HW_B)
    assert close(want["value_a"], 0.99) and close(want["value_b"], 0.825)
    assert close(want["estimate"], 0.01 - 0.175) and want["better"] == HW_A
    want = continuous_row("velocity_m_s", "all", SIM_A, SIM_B)
    assert close(want["value_a"] - 1, 0.035 / 3) and close(want["value_b"], 0.96)
    assert close(want["estimate"], 0.035 / 3 - 0.04)


def test_push_success_counts_by_hand():
    assert success_row(HW_A, HW_B)["n"] == (14, 10) and success_row(HW_A, HW_B)["conditions"] == 6
    want = success_row(HW_A, HW_B)
    assert (want["value_a"], want["value_b"]) == (11 / 14, 5 / 10)


def test_cost_of_transport_is_energy_per_metre_over_m_g():
    """Dividing every value by m g scales the difference and its interval and leaves the test unchanged."""
    cot, jm = expected_with_mass(), continuous_row("energy_j_per_m", "all", HW_A, HW_B)
    for f in ("estimate", "ci_low", "ci_high"):
        assert close(cot[f] * MASS_KG * G, jm[f])
    assert close(cot["p_value"], jm["p_value"])


def test_holm_by_hand_on_the_hardware_pair():
    """Energy, drift 1 s, velocity, |error| 1 s, then impulse -y, success, impulse +x: the last
    three share the running maximum 3 p(-y)."""
    want = expected_verdict(("hardware",))
    p = {k[:2]: w.get("p_value") for k, w in want.items()}
    order = [("energy_j_per_m", "all"), ("rotation_drift_m", "1 s"), ("velocity_m_s", "all"),
             ("rotation_abs_error_deg", "1 s"), ("push_impulse_tolerance", "-y"), ("push_success", "all"),
             ("push_impulse_tolerance", "+x")]
    assert [p[k] for k in order] == sorted(p[k] for k in order)
    assert sum(v is not None for v in p.values()) == len(order)
    holm = {k[:2]: w.get("holm") for k, w in want.items()}
    for i, factor in enumerate((7, 6, 5, 4)):
        assert close(holm[order[i]], factor * p[order[i]])
    for k in order[4:]:
        assert close(holm[k], 3 * p[order[4]])
