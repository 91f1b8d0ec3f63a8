"""The push comparison model: which of two sides withstands the larger impulse, and how sure.

For one direction and two sides (two controllers of one source, or one controller's
hardware and simulated trials) the run push trials, grouped by impulse, duration and
side, are fitted with a binomial logistic regression of survival on impulse with a side
term::

    logit P(survive) = b0 + b1 * z + g * [side b]            z = (log J - mean log J) / sd log J

on the log of the impulse J, so that the side term stretches the impulse axis: side b's
survival curve is side a's with every impulse divided by a factor, and that factor is the
J50 ratio (the parallel-line model of relative potency in bioassay; a curve in J itself
with a common slope cannot hold two sides one of which withstands 1.3 times the other's
impulse at every level of survival). It is fitted by Firth's penalised likelihood (:mod:`sawbench.report.stats.firth`), which has a finite
maximum also when a side never fell or fell at every push, and whose likelihood-ratio
tests keep their level at a push campaign's sample sizes (``benchmarks/calibrate_verdict.py``
measures it: 4.9 % false positives at 5 % on the shipped protocol's design, where plain
maximum likelihood gave 5.8 %). A duration term ``+ d * t`` is added where the data vary
duration independently of the impulse and kept when its penalised likelihood-ratio test
(1 df) finds it at ``ALPHA_TERM``; the J50s are then those at the trial-weighted mean
duration (``reference_duration_ms``). The side x impulse interaction is tested only as a
check of the common slope (``slopes_differ``).

The effect is the J50 ratio R = J50_a / J50_b (J50: the impulse survived with
probability 0.5), log R = sd * g / b1. Its test is the penalised likelihood-ratio test of
``g = 0``, which is R = 1; its interval at any level is the profile penalised-likelihood
interval of R: the ratios r whose constrained fit (R held at r: g = b1 log r / sd, a
linear constraint) the same test does not reject. So the interval excludes 1 exactly when the test rejects, at every
level, and the verdict can state it at its Holm level.

Each side's status comes from its own trials, as the impulse-tolerance table gives it
(:func:`sawbench.report.metrics.tolerance.tolerance_from_levels`, pooled over
durations): a side that never fell (or fell at every push, or whose J50 lies outside the
tested impulses) has a bound, never a point J50 (``bound_a``: ``more_than``, ``less_than``;
``between`` for a side whose survivals and falls are separated, ``value_a_high`` its upper
end); the ratio is then a one-sided bound ("at least x2.5": the lower end of the interval,
``effect_bound`` ``at_least``) or, with both sides bracketed, a range. Nothing is
extrapolated beyond the tested impulses.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
import pandas as pd
from scipy import stats as _st

from sawbench.report.metrics.frame import RUN, prepare
from sawbench.report.metrics.tolerance import tolerance_from_arrays
from sawbench.report.stats.firth import fit_firth, lr_pvalue
from sawbench.report.stats.twogroup import POWER, TwoGroup, untestable
from sawbench.report.verdict.ratioprofile import RATIO_LIMIT, RatioProfile
from sawbench.trials.trial import TestName

ALPHA_TERM = 0.05
TEST = "penalised likelihood-ratio test of the side term (1 df, Firth)"
METHOD = "J50 ratio, profile penalised-likelihood interval (Firth, common slope)"


@dataclass(frozen=True)
class Side:
    """One side's push trials in one direction: its status from its own data, and its J50 or bound."""

    name: str
    n: int
    successes: int
    impulse_min: float
    impulse_max: float
    status: str          # the impulse-tolerance table's status of the side's pooled trials
    bound: str | None = None     # None (a point J50), "more_than", "less_than" or "between"
    value: float = math.nan      # the J50, or the bound (the lower end for "between")
    value_high: float = math.nan  # the upper end for "between"
    note: str = ""

    @property
    def point(self) -> bool:
        return self.bound is None and math.isfinite(self.value)


@dataclass
class PushComparison:
    """The comparison of two sides' push trials in one direction (see the module docstring)."""

    result: TwoGroup
    a: Side
    b: Side
    effect_bound: str | None = None   # None, "at_least", "at_most" or "between"
    model: str = ""
    duration_term: bool = False
    reference_duration_ms: float = math.nan
    slopes_differ: bool = False
    interaction_p: float = math.nan
    reason: str = ""
    extras: dict = field(default_factory=dict)


class _Data:
    """Trials grouped by impulse, duration and side, with the impulse standardised."""

    def __init__(self, impulse: np.ndarray, duration: np.ndarray, side_b: np.ndarray, ok: np.ndarray):
        J, T = np.round(np.asarray(impulse, float), 9), np.asarray(duration, float)
        s, ok = np.asarray(side_b, np.int64), np.asarray(ok, np.int64)
        keep = ~(np.isnan(J) | np.isnan(T))
        J, T, s, ok = J[keep], T[keep], s[keep], ok[keep]
        order = np.lexsort((s, T, J))
        J, T, s, ok = J[order], T[order], s[order], ok[order]
        new = np.ones(J.size, bool)
        new[1:] = (J[1:] != J[:-1]) | (T[1:] != T[:-1]) | (s[1:] != s[:-1])
        starts = np.flatnonzero(new)
        self.J, self.T, self.s = J[starts], T[starts], s[starts].astype(float)
        self.n = np.diff(np.append(starts, J.size)).astype(float)
        self.k = np.add.reduceat(ok, starts).astype(float) if J.size else np.zeros(0)
        self.logJ = np.log(np.maximum(self.J, 1e-12))
        self.mu = float(np.average(self.logJ, weights=self.n))
        sd = float(np.sqrt(np.average((self.logJ - self.mu) ** 2, weights=self.n)))
        self.sd = sd if sd > 0 else 1.0
        self.t_ref = float(np.average(self.T, weights=self.n))
        tsd = float(np.sqrt(np.average((self.T - self.t_ref) ** 2, weights=self.n)))
        self.tsd = tsd if tsd > 0 else 1.0
        self.z = (self.logJ - self.mu) / self.sd
        self.t = (self.T - self.t_ref) / self.tsd

    def design(self, duration: bool, interaction: bool) -> np.ndarray:
        cols = [np.ones_like(self.z), self.z, self.s]
        if duration:
            cols.append(self.t)
        if interaction:
            cols.append(self.z * self.s)
        return np.column_stack(cols)

    def levels(self, side_b: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One side's impulses, trials and successes per impulse (pooled over durations)."""
        mine = self.s == (1.0 if side_b else 0.0)
        J, inverse = np.unique(self.J[mine], return_inverse=True)
        return J, np.bincount(inverse, self.n[mine], J.size), np.bincount(inverse, self.k[mine], J.size)


def _drop(k: int, idx: int) -> np.ndarray:
    """The constraint matrix T (k x k-1) that holds coefficient ``idx`` at 0."""
    return np.delete(np.eye(k), idx, axis=1)


def _lr(data: _Data, X: np.ndarray, full, idx: int) -> float:
    """p-value of the penalised likelihood-ratio test of coefficient ``idx`` = 0."""
    try:
        reduced = fit_firth(X, data.k, data.n, _drop(X.shape[1], idx), np.delete(full.theta, idx))
    except np.linalg.LinAlgError:
        return math.nan
    return lr_pvalue(2.0 * (full.loglik - reduced.loglik))


def side_of(data: _Data, side_b: bool, name: str) -> Side:
    """A side's status from its own trials (the impulse-tolerance table's, pooled over durations)."""
    J, trials, successes = data.levels(side_b)
    n, k = int(trials.sum()), int(successes.sum())
    lo = float(J.min()) if n else math.nan
    hi = float(J.max()) if n else math.nan
    tol = tolerance_from_arrays(J, trials, successes)
    st = tol["status"]
    base = dict(name=name, n=n, successes=k, impulse_min=lo, impulse_max=hi, status=st)
    rng = f"{lo:g}-{hi:g} N·s" if lo != hi else f"{lo:g} N·s"
    if st == "no_failures":
        return Side(**base, bound="more_than", value=hi, note=f"{name} did not fall at any tested impulse ({rng})")
    if st == "no_successes":
        return Side(**base, bound="less_than", value=lo, note=f"{name} fell at every tested impulse ({rng})")
    if st == "separated":
        return Side(**base, bound="between", value=tol["bracket_low_ns"], value_high=tol["bracket_high_ns"],
                    note=f"{name}'s survivals and falls are separated: its J50 lies between "
                         f"{tol['bracket_low_ns']:g} and {tol['bracket_high_ns']:g} N·s")
    if st == "above_tested_range":
        return Side(**base, bound="more_than", value=hi, note=f"{name}'s J50 lies above the tested impulses ({rng})")
    if st == "below_tested_range":
        return Side(**base, bound="less_than", value=lo, note=f"{name}'s J50 lies below the tested impulses ({rng})")
    if st == "ok":
        return Side(**base, value=float(tol["impulse_ns_50"]))
    return Side(**base, note=f"{name}: no J50 ({st.replace('_', ' ')}; tested {rng})")


def _effect_bound(a: Side, b: Side) -> tuple[str | None, str]:
    """How the ratio J50_a / J50_b is bounded given the sides' statuses, and why it has no point."""
    if a.point and b.point:
        return None, ""
    up_a = a.bound == "more_than" or (a.point and b.bound == "less_than")
    up_b = b.bound == "more_than" or (b.point and a.bound == "less_than")
    if a.bound == "more_than" and b.bound == "more_than" or a.bound == "less_than" and b.bound == "less_than":
        return "none", "both sides are beyond the tested impulses on the same side: no ratio to bound"
    if up_a and not up_b:
        return "at_least", "a side's J50 is a bound, so the ratio is one too"
    if up_b and not up_a:
        return "at_most", "a side's J50 is a bound, so the ratio is one too"
    if a.bound in (None, "between") and b.bound in (None, "between") and (a.bound or b.bound) == "between" \
            and math.isfinite(a.value) and math.isfinite(b.value):
        return "between", "a side's J50 is bracketed, so the ratio is a range"
    return "none", "a side has no J50 (see its note): no ratio"


def compare_pair(df: pd.DataFrame, side_col: str, a: str, b: str, *, kind: str = "controllers", fixed: str = "",
                 direction: str = "") -> PushComparison:
    """The push comparison model for the run trials of sides ``a`` and ``b`` in ``df`` (one direction).

    ``df`` holds prepared push rows (``impulse_ns``, ``duration_ms``, ``fell`` and the
    ``side_col`` column). ``result.estimate`` is J50_a / J50_b (NaN when it is only bounded).
    """
    side, fell = df[side_col].to_numpy(object), df["fell"].to_numpy(object)
    impulse = df["impulse_ns"].to_numpy(float)
    keep = ((side == a) | (side == b)) & ~pd.isna(fell) & ~np.isnan(impulse)
    is_b = side[keep] == b
    ok = ~fell[keep].astype(bool)
    data = _Data(impulse[keep], df["duration_ms"].to_numpy(float)[keep], is_b, ok)
    na, nb = int((~is_b).sum()), int(is_b.sum())

    def empty(reason: str, sa: Side | None = None, sb: Side | None = None, identical: bool = False):
        sa = sa or Side(a, na, int(ok[~is_b].sum()), math.nan, math.nan, "no_trials")
        sb = sb or Side(b, nb, int(ok[is_b].sum()), math.nan, math.nan, "no_trials")
        return PushComparison(untestable(TEST, METHOD, math.nan, na, nb, reason, identical), sa, sb, reason=reason)

    if na == 0 or nb == 0:
        return empty("a side has no push trials run in this direction")
    sa, sb = side_of(data, False, a), side_of(data, True, b)
    same = _same_counts(data)
    k_total = int(data.k.sum())
    if k_total in (0, int(data.n.sum())):
        what = "no push was survived by either side" if k_total == 0 else "neither side fell"
        return empty(f"{what}, so there is no survival curve to compare", sa, sb, identical=same)
    if np.unique(data.J).size < 2:
        return empty("fewer than two impulses tested", sa, sb, identical=same)
    X = data.design(False, False)
    if np.linalg.matrix_rank(X) < X.shape[1]:
        return empty("the sides were tested at impulses that allow no common curve", sa, sb)
    try:
        fit = fit_firth(X, data.k, data.n)
    except np.linalg.LinAlgError:
        return empty("the model cannot be fitted (singular information)", sa, sb)
    out = PushComparison(result=None, a=sa, b=sb)  # type: ignore[arg-type]
    # the duration term, where duration varies independently of impulse, kept if its test says so
    Xd = data.design(True, False)
    if np.unique(data.T).size > 1 and np.linalg.matrix_rank(Xd) == Xd.shape[1]:
        try:
            fd = fit_firth(Xd, data.k, data.n, theta0=np.append(fit.theta, 0.0))
            if _lr(data, Xd, fd, 3) < ALPHA_TERM:
                fit, X, out.duration_term = fd, Xd, True
                out.reference_duration_ms = data.t_ref
        except np.linalg.LinAlgError:
            pass
    # the common slope checked (never used for the estimates)
    X2 = np.column_stack([X, data.z * data.s])
    if np.linalg.matrix_rank(X2) == X2.shape[1]:
        try:
            f2 = fit_firth(X2, data.k, data.n, theta0=np.append(fit.theta, 0.0))
            out.interaction_p = _lr(data, X2, f2, X2.shape[1] - 1)
        except np.linalg.LinAlgError:
            pass
    out.slopes_differ = bool(out.interaction_p < ALPHA_TERM)
    out.model = "impulse + side" + (" + duration" if out.duration_term else "") + " (common slope)"
    b0, b1, g = fit.beta[0], fit.beta[1], fit.beta[2]
    reasons = []
    if not b1 < 0:
        reasons.append("the fitted survival does not fall with impulse: no J50 ratio")
        result = TwoGroup(TEST, METHOD, math.nan, _lr(data, X, fit, 2), na, nb, identical=same)
        out.result, out.reason, out.effect_bound = result, "; ".join(reasons), "none"
        return out
    j50a = _exp(data.mu - data.sd * b0 / b1)
    j50b = _exp(data.mu - data.sd * (b0 + g) / b1)
    log_ratio = data.sd * g / b1
    if abs(log_ratio) > math.log(RATIO_LIMIT):
        reasons.append(f"the fitted J50s differ by more than a factor of {RATIO_LIMIT:g}: no ratio")
        result = TwoGroup(TEST, METHOD, math.nan, _lr(data, X, fit, 2), na, nb, identical=same)
        out.result, out.reason, out.effect_bound = result, "; ".join(reasons), "none"
        out.a, out.b = _with_model_j50(sa, j50a), _with_model_j50(sb, j50b)
        return out
    # a point J50 only for a side whose own trials give one and whose model J50 lies in its tested range
    sa = _with_model_j50(sa, j50a)
    sb = _with_model_j50(sb, j50b)
    out.a, out.b = sa, sb
    bound, why = _effect_bound(sa, sb)
    out.effect_bound = bound
    if why:
        reasons.append(why)
    if out.slopes_differ:
        reasons.append(f"the survival curves' slopes differ (interaction p = {out.interaction_p:.2g}): the J50 "
                       "ratio summarises a difference that changes with impulse")
    profile = RatioProfile(data, X, fit, math.exp(log_ratio))
    p = lr_pvalue(profile.statistic(0.0))
    estimate = math.exp(log_ratio) if bound is None else math.nan
    se = profile.log_ratio_se()

    def interval(level: float) -> tuple[float, float]:
        lo, hi = profile.interval(level)
        if bound == "at_least":
            hi = math.inf
        elif bound == "at_most":
            lo = 0.0
        elif bound == "none":
            return math.nan, math.nan
        return lo, hi

    def mde(level: float, power: float = POWER) -> float:
        z = _st.norm.ppf(0.5 + level / 2.0) + _st.norm.ppf(power)
        return float(math.exp(z * se)) if math.isfinite(se) else math.nan

    out.result = TwoGroup(TEST, METHOD, estimate, p, na, nb, identical=same, _interval=interval, _mde=mde)
    out.reason = "; ".join(reasons)
    out.extras = {"j50_a_model": j50a, "j50_b_model": j50b}
    return out


def _exp(x: float) -> float:
    """exp(x), infinite instead of an overflow (a J50 far beyond any impulse)."""
    return math.exp(x) if x < 700 else math.inf


def _with_model_j50(side: Side, j50: float) -> Side:
    """The side with the model's J50 where its own trials give a point one in its tested range."""
    if not side.point:
        return side
    if side.impulse_min <= j50 <= side.impulse_max:
        return Side(**{**side.__dict__, "value": float(j50)})
    bound = "more_than" if j50 > side.impulse_max else "less_than"
    value = side.impulse_max if bound == "more_than" else side.impulse_min
    where = "above" if bound == "more_than" else "below"
    return Side(**{**side.__dict__, "bound": bound, "value": value,
                   "note": f"{side.name}'s J50 lies {where} the tested impulses "
                           f"({side.impulse_min:g}-{side.impulse_max:g} N·s)"})


def _same_counts(data: _Data) -> bool:
    """Both sides ran the same conditions with the same successes and trials in each."""
    a = {(j, t): (n, k) for j, t, s, n, k in zip(data.J, data.T, data.s, data.n, data.k) if s == 0}
    b = {(j, t): (n, k) for j, t, s, n, k in zip(data.J, data.T, data.s, data.n, data.k) if s == 1}
    return a == b


def push_model_comparisons(records: pd.DataFrame) -> list[tuple[str, str, str, str, str, PushComparison]]:
    """The push comparison model for every pair of sides, per direction.

    Returns ``(kind, fixed, direction, a, b, comparison)``: kind ``controllers`` compares every
    pair of controllers within one source (``fixed`` = the source), kind ``sim_vs_hardware``
    each controller's hardware trials (a) with its simulated ones (b; ``fixed`` = controller).
    Only run trials (status done) enter; trials the stop rule skipped are not failures.
    """
    df = prepare(records, TestName.PUSH)
    cols = ["controller", "source", "direction", "impulse_ns", "duration_ms", "fell"]
    run = df.loc[(df["status"] == RUN) & df["fell"].notna() & df["impulse_ns"].notna(), cols]
    run = run.astype({"controller": object, "source": object, "direction": object, "fell": object})
    out = []
    for (src, direction), grp in run.groupby(["source", "direction"], sort=True):
        for a, b in combinations(sorted(grp["controller"].unique()), 2):
            out.append(("controllers", src, direction, a, b,
                        compare_pair(grp, "controller", a, b, kind="controllers", fixed=src, direction=direction)))
    for (ctrl, direction), grp in run.groupby(["controller", "direction"], sort=True):
        if {"hardware", "sim"} <= set(grp["source"]):
            out.append(("sim_vs_hardware", ctrl, direction, "hardware", "sim",
                        compare_pair(grp, "source", "hardware", "sim", kind="sim_vs_hardware", fixed=ctrl,
                                     direction=direction)))
    return out


__all__ = ["METHOD", "PushComparison", "Side", "TEST", "compare_pair", "push_model_comparisons", "side_of"]
