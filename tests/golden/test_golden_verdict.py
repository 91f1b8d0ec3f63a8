"""The golden campaign folder reported; every verdict row against values computed here.

:func:`sawbench.report.build_report` runs on a copy of ``tests/golden/campaign/`` (as in
``test_golden_campaign.py``) and each row of ``summary.json``'s ``verdict`` is compared with
numbers worked out in this file without sawbench's code: the outcomes are read from the
folder's ``schedule.csv`` and ``store.sqlite`` with ``csv`` and ``sqlite3`` (latest version of
each trial), then

- push success: counts by hand, Newcombe's hybrid score interval (his method 10) from the
  Wilson interval written out, Fisher's exact test from the hypergeometric probabilities;
- rotation |error| and drift, velocity, J/m and cost of transport: Welch's difference, its
  interval and test from the closed form, Welch-Satterthwaite degrees of freedom by hand
  (scipy only for the t distribution); velocity on each trial's distance from the command,
  "better" = closer to it (docs/summary-json.md);
- impulse tolerance per direction: the binomial log-likelihood of the grouped trials
  (impulse x side) maximised with ``scipy.optimize.minimize`` in a parametrisation of this
  file's own (impulse centred at 30 N·s, per 10 N·s), Firth's penalised likelihood
  l + 1/2 log det I where the data are separated (the ``-y`` direction is: exhibited
  below), the J50s, their ratio with the delta-method interval on its log, the
  (penalised) likelihood-ratio test of the side term, and Fieller's condition for a
  bounded interval, which decides the row's ``reason``;
- Holm: the step-down adjustment written out.

Closed forms agree to 1e-9, optimised fits to 1e-6 (relative above 1). Each ``statement``
is parsed and its numbers checked against the values here at the precision it prints.

The golden folder has no robot mass (hardware records carry none), so the cost of
transport is checked twice: undefined with its reason in the plain report, and computed
in a second report given ``robot_mass_kg``. It has one source (hardware), so there are
no ``sim_vs_hardware`` rows to check.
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
GOLDEN = HERE / "campaign"
Z = statistics.NormalDist().inv_cdf(0.975)     # two-sided 95 %
G = 9.80665                                    # standard gravity (m/s^2), cost of transport W / (m g d)
MASS_KG = 48.0                                 # the robot mass given to the second report
A, B = "a (hardware)", "b (hardware)"
DIRECTION_WORDS = {"+x": "forward (+x)", "-y": "sideways (-y)"}

#: The verdict rows the golden folder gives, in the documented order (metric, then group).
EXPECTED_ROWS = [
    ("push_impulse_tolerance", "+x"), ("push_impulse_tolerance", "-y"), ("push_success", "all"),
    ("rotation_abs_error_deg", "1 s"), ("rotation_abs_error_deg", "5 s"),
    ("rotation_drift_m", "1 s"), ("rotation_drift_m", "5 s"),
    ("velocity_m_s", "all"), ("energy_j_per_m", "all"), ("cost_of_transport", "all"),
]


# -- comparisons ------------------------------------------------------------------------------


def close(got, want, tol: float = 1e-9) -> bool:
    """Equal to ``tol`` (absolute up to 1, relative above)."""
    return got is not None and abs(got - want) <= tol * max(1.0, abs(want))


def shown(text: str, value: float, digits: int) -> bool:
    """``text`` is ``value`` rounded to ``digits`` significant digits (within half a unit of the last)."""
    unit = 10.0 ** (math.floor(math.log10(abs(value))) - digits + 1)
    return abs(float(text) - value) <= 0.5 * unit * (1 + 1e-9)


def p_shown(text: str, p: float) -> bool:
    """``text`` is the p-value as the statements print it: "< 0.001" or "= " and two digits."""
    if p < 0.001:
        return text == "< 0.001"
    return text.startswith("= ") and shown(text[2:], p, 2)


# -- the folder's outcomes, read without sawbench ---------------------------------------------


def read_folder(folder: Path) -> list[dict]:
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
        out.append({**row, "status": rec["status"] if rec else "pending", "record": rec or {}})
    return out


TRIALS = read_folder(GOLDEN)


def done(test: str) -> list[dict]:
    return [t for t in TRIALS if t["test"] == test and t["status"] == "done"]


def push_groups() -> dict[str, list[tuple[float, int, int, int]]]:
    """direction -> [(impulse N·s, side b?, trials run, survived)] of the run push trials."""
    n, k = Counter(), Counter()
    for t in done("push"):
        if t["record"].get("fell") is None:
            continue
        key = (t["direction"], float(t["force_n"]) * float(t["duration_ms"]) / 1000.0, int(t["controller"] == "b"))
        n[key] += 1
        k[key] += int(not t["record"]["fell"])
    out: dict[str, list] = {}
    for key in sorted(n):
        out.setdefault(key[0], []).append((key[1], key[2], n[key], k[key]))
    return out


def values(test: str, controller: str, value, where=lambda t: True) -> list[float]:
    return [value(t) for t in done(test) if t["controller"] == controller and where(t)]


def rotation_values(controller: str, duration: str, field: str) -> list[float]:
    return values("rotation", controller, lambda t: t["record"][field], lambda t: t["duration_s"] == duration)


def walks(controller: str) -> list[tuple[float, float, float, float]]:
    """(distance m, positive work J, duration s, commanded m/s) of the done walks."""
    return values("velocity", controller, lambda t: (t["record"]["distance_m"], t["record"]["positive_work_j"],
                                                    float(t["duration_s"]), math.hypot(float(t["velocity_x_m_s"]),
                                                                                       float(t["velocity_y_m_s"]))))


def test_what_the_store_holds():
    """The grouped outcomes as the sheets state them (make_golden.py), so the reading above is right."""
    assert push_groups() == {
        "+x": [(15.8, 0, 3, 3), (15.8, 1, 3, 3), (30.0, 0, 3, 3), (30.0, 1, 1, 0), (42.8, 0, 2, 1), (42.8, 1, 2, 1)],
        "-y": [(15.8, 0, 3, 3), (15.8, 1, 2, 1), (30.0, 0, 2, 1), (30.0, 1, 1, 0), (42.8, 0, 1, 0), (42.8, 1, 1, 0)],
    }
    assert rotation_values("a", "5", "drift_m") == [0.05, 0.03]        # the corrected version
    assert rotation_values("b", "5", "angle_error_deg") == [20.0]      # b's second 5 s trial is pending
    assert [w[:2] for w in walks("b")] == [(8.0, 1800.0), (8.5, 1900.0)]   # b's third walk aborted


# -- the reports --------------------------------------------------------------------------------


def _report(tmp_path_factory, **kw) -> tuple[dict, str]:
    tmp = tmp_path_factory.mktemp("golden_verdict")
    folder = Path(shutil.copytree(GOLDEN, tmp / "campaign"))   # opening a store writes next to it
    build_report(folder, tmp / "report", formats=(), **kw)
    text = (tmp / "report" / "summary.json").read_text(encoding="utf-8")
    return json.loads(text), text


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    return _report(tmp_path_factory)


@pytest.fixture(scope="module")
def with_mass(tmp_path_factory):
    return _report(tmp_path_factory, robot_mass_kg=MASS_KG)


@pytest.fixture(scope="module")
def verdict(plain) -> list[dict]:
    return plain[0]["verdict"]


def one(rows, metric, group) -> dict:
    found = [r for r in rows if (r["metric"], r["group"]) == (metric, group)]
    assert len(found) == 1, (metric, group, found)
    return found[0]


def test_the_rows_are_every_metric_and_group_of_one_controller_pair(verdict):
    assert [(r["metric"], r["group"]) for r in verdict] == EXPECTED_ROWS
    assert all((r["a"], r["b"], r["kind"]) == (A, B, "controllers") for r in verdict)


def test_undefined_numbers_are_null_in_the_file_never_nan(plain):
    _, text = plain
    assert "NaN" not in text and "Infinity" not in text


# -- Welch, closed form -----------------------------------------------------------------------


def welch(x: list[float], y: list[float]) -> dict:
    """Difference of means, its 95 % interval and the two-sided p-value, Welch-Satterthwaite df."""
    nx, ny = len(x), len(y)
    mx, my = sum(x) / nx, sum(y) / ny
    vx = sum((v - mx) ** 2 for v in x) / (nx - 1)
    vy = sum((v - my) ** 2 for v in y) / (ny - 1)
    se2 = vx / nx + vy / ny
    df = se2 ** 2 / ((vx / nx) ** 2 / (nx - 1) + (vy / ny) ** 2 / (ny - 1))
    d, se = mx - my, math.sqrt(se2)
    q = stats.t.ppf(0.975, df)
    return {"estimate": d, "ci_low": d - q * se, "ci_high": d + q * se,
            "p_value": 2 * stats.t.sf(abs(d / se), df), "df": df}


def better_lower(w: dict) -> str | None:
    """Lower is better: the interval of a - b wholly below 0 -> a, wholly above -> b."""
    return A if w["ci_high"] < 0 else B if w["ci_low"] > 0 else None


def check_numbers(row: dict, va: float, vb: float, w: dict, better: str | None) -> None:
    assert close(row["value_a"], va) and close(row["value_b"], vb)
    for f in ("estimate", "ci_low", "ci_high", "p_value"):
        assert close(row[f], w[f]), f
    assert row["better"] == better
    assert row["test"] == "Welch's t-test (two-sided)"


def check_statement(row: dict, what: str, unit: str, va: float, vb: float, w: dict, holm: float) -> None:
    """The sentence of a lower-is-better row, its numbers at the precision printed."""
    s = row["statement"]
    u = f" {unit}" if unit else ""
    if row["better"] is None:
        m = re.fullmatch(rf"no detectable difference in {re.escape(what)} \(difference (\S+){re.escape(u)}, "
                         r"(\S+) to (\S+), Welch p (.+)\)", s)
        assert m, s
        assert shown(m[1], w["estimate"], 2) and shown(m[2], w["ci_low"], 2) and shown(m[3], w["ci_high"], 2)
        assert p_shown(m[4], w["p_value"])
        return
    win, lose = ("a", "b") if row["better"] == A else ("b", "a")
    f = 1.0 if row["better"] == A else -1.0          # amount lower = f * (b - a)
    vw, vl = (va, vb) if row["better"] == A else (vb, va)
    m = re.fullmatch(rf"{win} has lower {re.escape(what)} than {lose} \((\S+) vs (\S+){re.escape(u)}, "
                     rf"(\S+){re.escape(u)} lower, (\S+) to (\S+), Welch p (.+?)(; not significant after Holm's "
                     r"adjustment \(Holm p (.+)\))?\)", s)
    assert m, s
    assert shown(m[1], vw, 3) and shown(m[2], vl, 3) and shown(m[3], -f * w["estimate"], 2)
    low, high = sorted((-f * w["ci_low"], -f * w["ci_high"]))
    assert shown(m[4], low, 2) and shown(m[5], high, 2) and p_shown(m[6], w["p_value"])
    assert (m[7] is not None) == (holm >= 0.05)
    if m[7]:
        assert p_shown(m[8], holm)


ROTATION = [("rotation_abs_error_deg", "|angular error|", "deg", "angle_error_deg", abs),
            ("rotation_drift_m", "drift", "m", "drift_m", lambda v: v)]


@pytest.mark.parametrize("metric,what,unit,field,f", ROTATION, ids=[r[0] for r in ROTATION])
def test_rotation_one_second_rows_are_welch(verdict, metric, what, unit, field, f):
    xa = [f(v) for v in rotation_values("a", "1", field)]
    xb = [f(v) for v in rotation_values("b", "1", field)]
    assert (len(xa), len(xb)) == (2, 2)
    w = welch(xa, xb)
    row = one(verdict, metric, "1 s")
    check_numbers(row, statistics.fmean(xa), statistics.fmean(xb), w, better_lower(w))
    assert (row["n_a"], row["n_b"]) == (2, 2) and row["reason"] is None
    check_statement(row, f"{what} (1 s)", unit, statistics.fmean(xa), statistics.fmean(xb), w,
                    holm_by_hand(verdict)[(metric, "1 s")])


def test_rotation_one_second_values_by_hand(verdict):
    """|error| a: 2.5, 1.5 and b: 8, 6 deg; drift a: 0, 0.02 and b: 0.10, 0.12 m, worked out once."""
    # |error|: d = 2 - 7 = -5, s^2 = 0.5 and 2, se^2 = 0.25 + 1 = 1.25, df = 1.25^2 / (0.0625 + 1)
    w = welch([2.5, 1.5], [8.0, 6.0])
    assert close(w["estimate"], -5.0) and close(w["df"], 1.5625 / 1.0625)
    assert close(w["ci_high"] - w["ci_low"], 2 * stats.t.ppf(0.975, 1.5625 / 1.0625) * math.sqrt(1.25))
    # drift: d = 0.01 - 0.11 = -0.1, s^2 = 0.0002 both, se^2 = 0.0002, df = 2 (equal n and variances)
    w = welch([0.0, 0.02], [0.10, 0.12])
    assert close(w["estimate"], -0.1) and close(w["df"], 2.0)
    assert close(w["ci_high"], -0.1 + stats.t.ppf(0.975, 2) * math.sqrt(0.0002))
    assert one(verdict, "rotation_drift_m", "1 s")["better"] == A      # the interval is below 0


@pytest.mark.parametrize("metric,what,unit,field,f", ROTATION, ids=[r[0] for r in ROTATION])
def test_rotation_five_second_rows_have_one_b_trial_and_no_interval(verdict, metric, what, unit, field, f):
    xa = [f(v) for v in rotation_values("a", "5", field)]
    xb = [f(v) for v in rotation_values("b", "5", field)]
    assert (len(xa), len(xb)) == (2, 1)
    row = one(verdict, metric, "5 s")
    assert close(row["value_a"], statistics.fmean(xa)) and close(row["value_b"], xb[0])
    assert close(row["estimate"], statistics.fmean(xa) - xb[0])
    assert all(row[k] is None for k in ("ci_low", "ci_high", "p_value", "p_value_holm", "better"))
    assert (row["n_a"], row["n_b"]) == (2, 1)
    assert row["reason"] == ("fewer than 2 trials in a group: no interval; fewer than 2 trials in a group; "
                             "no p-value, so no Holm-adjusted p-value")
    m = re.fullmatch(rf"no detectable difference in {re.escape(what)} \(5 s\) \(difference (\S+) {unit}, "
                     r"interval undefined, Welch p undefined\)", row["statement"])
    assert m and shown(m[1], statistics.fmean(xa) - xb[0], 2), row["statement"]


def test_velocity_row_compares_the_distance_from_the_command(verdict):
    va = [d / t for d, _, t, _ in walks("a")]
    vb = [d / t for d, _, t, _ in walks("b")]
    (cmd,) = {c for *_, c in walks("a") + walks("b")}
    # Each trial's distance from the command, on the side where its controller's mean lies.
    sa = 1.0 if statistics.fmean(va) >= cmd else -1.0
    sb = 1.0 if statistics.fmean(vb) >= cmd else -1.0
    assert (sa, sb) == (-1.0, -1.0)              # both walk slower than commanded
    w = welch([sa * (v - cmd) for v in va], [sb * (v - cmd) for v in vb])
    closer = better_lower(w)                     # lower distance from the command is better
    row = one(verdict, "velocity_m_s", "all")
    check_numbers(row, statistics.fmean(va), statistics.fmean(vb), w, closer)
    assert closer == A and abs(statistics.fmean(va) - cmd) < abs(statistics.fmean(vb) - cmd)
    assert close(row["command_m_s"], cmd) and (row["n_a"], row["n_b"]) == (3, 2) and row["reason"] is None
    # both below the command: the difference of distances is the difference of velocities, negated
    assert close(row["estimate"], -(statistics.fmean(va) - statistics.fmean(vb)))
    m = re.fullmatch(r"a walks closer to the 1 m/s command than b \((\S+) vs (\S+) m/s; (\S+) m/s closer, "
                     r"(\S+) to (\S+), Welch p (.+?)(; not significant after Holm's adjustment \(Holm p (.+)\))?\)",
                     row["statement"])
    assert m, row["statement"]
    assert shown(m[1], statistics.fmean(va), 3) and shown(m[2], statistics.fmean(vb), 3)
    assert shown(m[3], -w["estimate"], 2) and shown(m[4], -w["ci_high"], 2) and shown(m[5], -w["ci_low"], 2)
    holm = holm_by_hand(verdict)[("velocity_m_s", "all")]
    assert p_shown(m[6], w["p_value"]) and (m[7] is not None) == (holm >= 0.05)
    if m[7]:
        assert p_shown(m[8], holm)


def test_energy_per_metre_row_is_welch_on_per_trial_work_per_metre(verdict):
    ea = [wk / d for d, wk, _, _ in walks("a")]
    eb = [wk / d for d, wk, _, _ in walks("b")]
    w = welch(ea, eb)
    row = one(verdict, "energy_j_per_m", "all")
    check_numbers(row, statistics.fmean(ea), statistics.fmean(eb), w, better_lower(w))
    assert row["better"] == A and (row["n_a"], row["n_b"]) == (3, 2) and row["reason"] is None
    check_statement(row, "energy per metre", "J/m", statistics.fmean(ea), statistics.fmean(eb), w,
                    holm_by_hand(verdict)[("energy_j_per_m", "all")])


def test_cost_of_transport_needs_a_robot_mass(verdict):
    row = one(verdict, "cost_of_transport", "all")
    assert all(row[k] is None for k in ("value_a", "value_b", "estimate", "ci_low", "ci_high", "p_value",
                                        "p_value_holm", "better"))
    assert row["reason"].startswith("robot mass unknown for a side: no cost of transport")
    assert row["statement"].startswith("cost of transport (all): no comparison (robot mass unknown")


def test_cost_of_transport_with_a_robot_mass_is_welch_on_w_over_mgd(with_mass):
    rows = with_mass[0]["verdict"]
    assert [(r["metric"], r["group"]) for r in rows] == EXPECTED_ROWS
    ca = [wk / (MASS_KG * G * d) for d, wk, _, _ in walks("a")]
    cb = [wk / (MASS_KG * G * d) for d, wk, _, _ in walks("b")]
    w = welch(ca, cb)
    row = one(rows, "cost_of_transport", "all")
    check_numbers(row, statistics.fmean(ca), statistics.fmean(cb), w, better_lower(w))
    assert row["reason"] is None and (row["n_a"], row["n_b"]) == (3, 2)
    # dividing every value by m g scales the difference and interval and leaves the test unchanged
    jm = one(rows, "energy_j_per_m", "all")
    assert close(row["estimate"] * MASS_KG * G, jm["estimate"]) and close(row["p_value"], jm["p_value"])
    check_statement(row, "cost of transport", "", statistics.fmean(ca), statistics.fmean(cb), w,
                    holm_by_hand(rows)[("cost_of_transport", "all")])


# -- push success: Newcombe and Fisher ---------------------------------------------------------


def wilson(k: int, n: int) -> tuple[float, float]:
    p = k / n
    centre = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    half = Z / (1 + Z * Z / n) * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return centre - half, centre + half


def newcombe(ka: int, na: int, kb: int, nb: int) -> tuple[float, float, float]:
    """Newcombe's method 10: the difference with limits from the two Wilson intervals."""
    pa, pb = ka / na, kb / nb
    (la, ua), (lb, ub) = wilson(ka, na), wilson(kb, nb)
    d = pa - pb
    return d, d - math.sqrt((pa - la) ** 2 + (ub - pb) ** 2), d + math.sqrt((ua - pa) ** 2 + (pb - lb) ** 2)


def fisher_two_sided(ka: int, na: int, kb: int, nb: int) -> float:
    k, n = ka + kb, na + nb

    def prob(x):
        return math.comb(k, x) * math.comb(n - k, na - x) / math.comb(n, na)

    observed = prob(ka)
    return sum(prob(x) for x in range(max(0, na - (n - k)), min(k, na) + 1) if prob(x) <= observed * (1 + 1e-9))


def test_push_success_row(verdict):
    runs = {c: [t for t in done("push") if t["controller"] == c and t["record"].get("fell") is not None] for c in "ab"}
    conds = {c: {(t["direction"], t["force_n"], t["duration_ms"]) for t in runs[c]} for c in "ab"}
    shared = conds["a"] & conds["b"]
    assert len(shared) == 6                       # every condition: both ran at least its first repeat
    ka, kb = (sum(not t["record"]["fell"] for t in runs[c]) for c in "ab")
    na, nb = len(runs["a"]), len(runs["b"])
    assert (ka, na, kb, nb) == (11, 14, 5, 10)
    d, low, high = newcombe(ka, na, kb, nb)
    row = one(verdict, "push_success", "all")
    assert close(row["value_a"], ka / na) and close(row["value_b"], kb / nb)
    assert close(row["estimate"], d) and close(row["ci_low"], low) and close(row["ci_high"], high)
    assert row["test"] == "Fisher's exact test (two-sided)" and close(row["p_value"], fisher_two_sided(ka, na, kb, nb))
    assert low < 0 < high and row["better"] is None and row["reason"] is None
    assert (row["n_a"], row["n_b"]) == (na, nb) and "6 push conditions" in row["method"]
    m = re.fullmatch(r"no detectable difference in push success \(difference (\S+), (\S+) to (\S+), "
                     r"Fisher p (.+)\)", row["statement"])
    assert m, row["statement"]
    assert shown(m[1], d, 2) and shown(m[2], low, 2) and shown(m[3], high, 2) and p_shown(m[4], row["p_value"])


# -- impulse tolerance: the binomial likelihood maximised directly ------------------------------

CENTRE, SCALE = 30.0, 10.0     # this file's impulse parametrisation: (J - 30 N·s) / 10 N·s


def design(groups, side: bool = True, interaction: bool = False):
    J = np.array([g[0] for g in groups])
    s = np.array([g[1] for g in groups], float)
    u = (J - CENTRE) / SCALE
    cols = [np.ones_like(u), u] + ([s] if side else []) + ([u * s] if interaction else [])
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


def test_the_gradient_of_the_penalised_likelihood_is_right():
    X, n, k = design(push_groups()["-y"])
    beta = np.array([0.3, -1.1, -0.7])
    err = optimize.check_grad(lambda b: loglik(b, X, n, k, True)[0], lambda b: loglik(b, X, n, k, True)[1], beta)
    assert err < 1e-6


def separating(groups, eta) -> bool:
    """Is ``eta(J, [b])`` >= 0 at every survival and <= 0 at every fall (quasi-complete separation)?"""
    for J, s, n, k in groups:
        eta_i = eta(J, s)
        if (k > 0 and eta_i < 0) or (n - k > 0 and eta_i > 0):
            return False
    return True


def fit_direction(direction: str) -> dict:
    """J50s, ratio with its interval, LR test and Fieller's condition, from the direct maximisation."""
    groups = push_groups()[direction]
    # -y: a survives 30 N·s once and falls once, b survives 15.8 once and falls once; the plane
    # through both ties (30 - J for a, 15.8 - J for b) splits every survival from every fall,
    # so no finite maximum-likelihood estimate exists: Firth's penalised likelihood instead.
    firth = separating(groups, lambda J, s: (30.0 - J) * (1 - s) + (15.8 - J) * s)
    X, n, k = design(groups)
    beta, ll = maximise(X, n, k, firth)
    _, ll0 = maximise(X, n, k, firth, fixed_zero=2)    # side term 0, the full model's penalty
    lr = 2 * (ll - ll0)
    cov = np.linalg.inv(information(beta, X, n))       # inverse Fisher information at the estimate
    b0, b1, g = beta
    j50 = {"a": CENTRE - SCALE * b0 / b1, "b": CENTRE - SCALE * (b0 + g) / b1}
    j90 = {"a": CENTRE + SCALE * (math.log(9) - b0) / b1, "b": CENTRE + SCALE * (math.log(9) - b0 - g) / b1}
    # gradients of log J50 in (b0, b1, g), J50 = C - S (b0 [+ g]) / b1
    grad_a = np.array([-SCALE / b1, SCALE * b0 / b1 ** 2, 0.0]) / j50["a"]
    grad_b = np.array([-SCALE / b1, SCALE * (b0 + g) / b1 ** 2, -SCALE / b1]) / j50["b"]
    d = grad_a - grad_b
    se = math.sqrt(d @ cov @ d)
    ratio = j50["a"] / j50["b"]
    # Interaction (separate slopes), the model's check of the common slope. Without Firth it has
    # no maximum-likelihood estimate in +x (a survives all below 42.8 N·s and ties there: the
    # plane 42.8 - J for a, 0 for b), so there the check is not made.
    Xi, _, _ = design(groups, interaction=True)
    interaction_p = math.nan
    if firth or not separating(groups, lambda J, s: (42.8 - J) * (1 - s)):
        _, lli = maximise(Xi, n, k, firth)
        _, lli0 = maximise(Xi, n, k, firth, fixed_zero=3)
        interaction_p = stats.chi2.sf(2 * (lli - lli0), 1)
    tested = {s: [J for J, ss, _, _ in groups if ss == s] for s in (0, 1)}
    return {"firth": firth, "j50": j50, "j90": j90, "ratio": ratio, "ratio_low": ratio * math.exp(-Z * se),
            "ratio_high": ratio * math.exp(Z * se), "p_value": stats.chi2.sf(lr, 1),
            "interaction_p": interaction_p,
            # Fieller's interval for J_p is bounded only when b1^2 > z^2 Var(b1) (the slope's Wald test)
            "fieller_bounded": b1 ** 2 > Z * Z * cov[1, 1], "slope": b1,
            "tested": {"a": (min(tested[0]), max(tested[0])), "b": (min(tested[1]), max(tested[1]))},
            "both_outcomes": all(0 < sum(kk for _, ss, _, kk in groups if ss == s) < sum(nn for _, ss, nn, _ in groups
                                                                                   if ss == s) for s in (0, 1))}


@pytest.fixture(scope="module")
def fits() -> dict:
    return {d: fit_direction(d) for d in ("+x", "-y")}


@pytest.mark.parametrize("direction", ["+x", "-y"])
def test_impulse_tolerance_row(verdict, fits, direction):
    fit = fits[direction]
    row = one(verdict, "push_impulse_tolerance", direction)
    assert fit["firth"] == (direction == "-y")
    if fit["firth"]:
        assert row["test"] == "penalised likelihood-ratio test of the side term (1 df, Firth)"
        assert "Firth penalised likelihood (firthmodels) (separation)" in row["method"]
    else:
        assert row["test"] == "likelihood-ratio test of the side term (1 df)"
        assert "maximum likelihood" in row["method"]
    assert row["effect"] == "ratio" and row["unit"] == "N·s"
    assert close(row["value_a"], fit["j50"]["a"], 1e-6) and close(row["value_b"], fit["j50"]["b"], 1e-6)
    for f in ("ratio", "ratio_low", "ratio_high"):
        assert close(row["estimate" if f == "ratio" else f.replace("ratio_", "ci_")], fit[f], 1e-6), f
    assert close(row["p_value"], fit["p_value"], 1e-6)
    assert (row["n_a"], row["n_b"]) == tuple(sum(g[2] for g in push_groups()[direction] if g[1] == s) for s in (0, 1))
    # better: only when the ratio's interval excludes 1 (here it does not)
    assert fit["ratio_low"] < 1 < fit["ratio_high"] and row["better"] is None


@pytest.mark.parametrize("direction", ["+x", "-y"])
def test_impulse_tolerance_reason_and_statement(verdict, fits, direction):
    fit = fits[direction]
    row = one(verdict, "push_impulse_tolerance", direction)
    # Both sides survived and fell somewhere, the J90s are above zero impulse and the slopes do
    # not differ, so the only caveats are Fieller's (the common slope is not clearly below zero:
    # every J50 and J90 interval is unbounded) and a J50 outside the side's tested impulses.
    assert fit["both_outcomes"] and min(fit["j90"].values()) > 0
    assert math.isnan(fit["interaction_p"]) if direction == "+x" else fit["interaction_p"] >= 0.05
    assert fit["slope"] < 0 and not fit["fieller_bounded"]
    notes = []
    for side in ("a", "b"):
        notes += [f"{side}: J50 interval unbounded (Fieller: slope not clearly below zero)",
                  f"{side}: J90 interval unbounded (Fieller: slope not clearly below zero)"]
        lo, hi = fit["tested"][side]
        if not lo <= fit["j50"][side] <= hi:
            notes.append(f"{side}: J50 extrapolated beyond the tested impulses ({lo:g}-{hi:g} N·s)")
    assert row["reason"] == "; ".join(notes)
    assert ("a: J50 extrapolated" in row["reason"]) == (direction == "+x")   # a's +x J50 is above 42.8 N·s
    m = re.fullmatch(rf"no detectable difference in {re.escape(DIRECTION_WORDS[direction])} impulse tolerance "
                     r"\(J50 (\S+) vs (\S+) N·s, ratio (\S+)-(\S+), likelihood-ratio p (.+)\)", row["statement"])
    assert m, row["statement"]
    assert shown(m[1], fit["j50"]["a"], 3) and shown(m[2], fit["j50"]["b"], 3)
    assert shown(m[3], fit["ratio_low"], 2) and shown(m[4], fit["ratio_high"], 2) and p_shown(m[5], fit["p_value"])


# -- Holm --------------------------------------------------------------------------------------


def holm_by_hand(rows) -> dict:
    """Holm's step-down over the rows' finite p-values: sort, (m - i) p_(i), running maximum, cap 1."""
    ps = [((r["metric"], r["group"]), r["p_value"]) for r in rows if r["p_value"] is not None]
    ps.sort(key=lambda kp: kp[1])
    m = len(ps)
    out, running = {}, 0.0
    for i, (key, p) in enumerate(ps):
        running = max(running, min(1.0, (m - i) * p))
        out[key] = running
    return out


@pytest.mark.parametrize("report", ["plain", "with_mass"])
def test_holm_adjusted_p_values(report, request):
    rows = request.getfixturevalue(report)[0]["verdict"]
    adjusted = holm_by_hand(rows)
    assert len(adjusted) == (7 if report == "plain" else 8)     # the cost of transport joins with a mass
    for r in rows:
        key = (r["metric"], r["group"])
        if key in adjusted:
            assert close(r["p_value_holm"], adjusted[key]), key
        else:
            assert r["p_value_holm"] is None and "no Holm-adjusted p-value" in r["reason"]


def test_holm_by_hand_on_the_plain_report(verdict):
    """The family once more from the rounded-off order: energy, drift 1 s, velocity, |error| 1 s,
    then impulse -y, success, impulse +x; the last three share the running maximum 3 p(-y)."""
    p = {(r["metric"], r["group"]): r["p_value"] for r in verdict}
    order = [("energy_j_per_m", "all"), ("rotation_drift_m", "1 s"), ("velocity_m_s", "all"),
             ("rotation_abs_error_deg", "1 s"), ("push_impulse_tolerance", "-y"), ("push_success", "all"),
             ("push_impulse_tolerance", "+x")]
    assert [p[k] for k in order] == sorted(p[k] for k in order)
    holm = {r["metric"] + r["group"]: r["p_value_holm"] for r in verdict}
    assert close(holm["energy_j_per_mall"], 7 * p[order[0]])
    assert close(holm["rotation_drift_m1 s"], 6 * p[order[1]])
    assert close(holm["velocity_m_sall"], 5 * p[order[2]])
    assert close(holm["rotation_abs_error_deg1 s"], 4 * p[order[3]])
    for k in order[4:]:
        assert close(holm[k[0] + k[1]], 3 * p[order[4]])
