"""The push comparison model: which of two sides withstands the larger impulse, and how sure.

For one direction and two sides (two controllers of one source, or one controller's
hardware and simulated trials) the run push trials are fitted with a binomial logistic
regression of survival on impulse with a side term::

    logit P(survive) = b0 + b1 * J + g * [side b]                      (main model)

fitted by maximum likelihood (iteratively reweighted least squares, :func:`glm.fit_logit`,
which follows statsmodels' binomial GLM step for step) on the trials grouped by impulse,
duration and side. A duration term ``+ d * duration`` is
added where the data vary duration independently of the impulse (more than one
duration, and duration not a linear function of impulse: the protocol pushes at the same
impulse with different durations), and kept only when a likelihood-ratio test (1 df)
finds it improves the fit at ``ALPHA_TERM``; the J50s are then given at the reference
duration, the trial-weighted mean duration (``reference_duration_ms``).

``model`` names the model used. The controller effect is the likelihood-ratio test of
``g = 0`` in that model (1 df: a shift of the survival curve along the impulse axis).
The side x impulse interaction (separate slopes, ``+ h * J * [side b]``) is not used: the
model is fixed in advance rather than chosen by a pre-test, so its J50s and their ratio
keep their stated coverage. It is tested (LR, 1 df, ``interaction_p``) as a check of the
common slope; when that test rejects it (``slopes_differ``) the row's ``reason`` says the
ratio summarises a difference that changes with impulse.

Per side, J50 and J90 (the impulses survived with probability 0.5 and 0.9) come from the
side's intercept and slope, with Fieller's interval (:func:`sawbench.report.stats.logistic.fieller_interval`);
their ratio J50_a / J50_b has a 95 % interval from the delta method on the log of the
ratio (``RATIO_METHOD``).

Separation: before fitting, the main model's design is checked for complete or
quasi-complete separation (linear program of Konis 2007, ``firthmodels.detect_separation``),
which is common with stop-at-first-failure pushes (a side survives everything below
some impulse and falls at everything above). Then no finite maximum-likelihood estimate
exists and the model is refitted with Firth's penalised likelihood (``firthmodels``),
its covariance the inverse Fisher information at the penalised estimate, and every test
is the penalised likelihood-ratio test (Heinze & Schemper 2002). ``method`` says which
was used and ``separation`` whether it was found. A maximum-likelihood fit that does not
converge is refitted the same way. Nothing fails silently: every undefined number has a
``reason`` (and the tested impulse range of the side when its J50 cannot be estimated).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd
from firthmodels import FirthLogisticRegression, detect_separation
from scipy import stats as _st
from scipy.special import chdtrc as _chdtrc

from sawbench.report.metrics.frame import RUN, prepare
from sawbench.report.stats.glm import fit_logit
from sawbench.report.stats.core import CONFIDENCE, z_value
from sawbench.report.stats.logistic import fieller_interval

ALPHA_TERM = 0.05
ML = "maximum likelihood (IRLS, binomial, logit; checked against statsmodels GLM)"
FIRTH = "Firth penalised likelihood (firthmodels)"
LR_TEST = "likelihood-ratio test of the side term (1 df)"
PENALISED_LR_TEST = "penalised likelihood-ratio test of the side term (1 df, Firth)"
RATIO_METHOD = "delta method on the log of the J50 ratio"
#: Convergence tolerances of the Firth fit, tightest first (the last is firthmodels' default).
FIRTH_TOLERANCES = (1e-8, 1e-6, 1e-4)
PUSH_MODEL_COLUMNS = [
    "kind", "fixed", "direction", "a", "b", "n_a", "n_b", "successes_a", "successes_b",
    "j50_a", "j50_a_low", "j50_a_high", "j90_a", "j90_a_low", "j90_a_high",
    "j50_b", "j50_b_low", "j50_b_high", "j90_b", "j90_b_low", "j90_b_high",
    "impulse_min_a", "impulse_max_a", "impulse_min_b", "impulse_max_b", "reason_a", "reason_b",
    "ratio", "ratio_low", "ratio_high", "ratio_method", "lr_statistic", "p_value", "test",
    "model", "method", "separation", "duration_term", "duration_p", "slopes_differ", "interaction_p",
    "reference_duration_ms", "reason",
]


@dataclass
class _Fit:
    beta: np.ndarray
    cov: np.ndarray
    loglik: float
    firth: bool
    model: object = None  # the fitted FirthLogisticRegression (for its penalised LR tests)


class _Data:
    """Trials grouped by impulse, duration and side, with standardised covariates."""

    def __init__(self, impulse: np.ndarray, duration: np.ndarray, side_b: np.ndarray, ok: np.ndarray):
        """Group trials (impulse N·s, duration ms, 1 for side b, 1 if survived), sorted by the three keys."""
        J, T = np.round(np.asarray(impulse, float), 9), np.asarray(duration, float)
        s, ok = np.asarray(side_b, np.int64), np.asarray(ok, np.int64)
        keep = ~(np.isnan(J) | np.isnan(T))  # a trial with an unknown key is in no group
        J, T, s, ok = J[keep], T[keep], s[keep], ok[keep]
        order = np.lexsort((s, T, J))
        J, T, s, ok = J[order], T[order], s[order], ok[order]
        new = np.ones(J.size, bool)
        new[1:] = (J[1:] != J[:-1]) | (T[1:] != T[:-1]) | (s[1:] != s[:-1])
        starts = np.flatnonzero(new)
        self.J = J[starts]
        self.T = T[starts]
        self.s = s[starts].astype(float)
        self.n = np.diff(np.append(starts, J.size)).astype(float)
        self.k = np.add.reduceat(ok, starts).astype(float) if J.size else np.zeros(0)
        self.mu = float(np.average(self.J, weights=self.n))
        sd = float(np.sqrt(np.average((self.J - self.mu) ** 2, weights=self.n)))
        self.sd = sd if sd > 0 else 1.0
        self.t_ref = float(np.average(self.T, weights=self.n)) if np.isfinite(self.T).all() else math.nan
        tsd = float(np.sqrt(np.average((self.T - self.t_ref) ** 2, weights=self.n))) if np.isfinite(self.t_ref) else 0
        self.tsd = tsd if tsd > 0 else 1.0
        self.z = (self.J - self.mu) / self.sd
        self.t = (self.T - self.t_ref) / self.tsd if np.isfinite(self.t_ref) else np.zeros_like(self.J)
        self.ml_fits: dict = {}  # maximum-likelihood fits by design (see _fit_ml)

    def design(self, duration: bool, interaction: bool) -> np.ndarray:
        cols = [np.ones_like(self.z), self.z, self.s]
        if duration:
            cols.append(self.t)
        if interaction:
            cols.append(self.z * self.s)
        return np.column_stack(cols)

    def rows(self, X: np.ndarray):
        """One row per (group, outcome) present, weighted by its count (for Firth and separation)."""
        Xs, ys, ws = [], [], []
        for i in range(len(self.n)):
            if self.k[i] > 0:
                Xs.append(X[i]), ys.append(1), ws.append(self.k[i])
            if self.n[i] - self.k[i] > 0:
                Xs.append(X[i]), ys.append(0), ws.append(self.n[i] - self.k[i])
        return np.array(Xs), np.array(ys), np.array(ws, float)


def _fit_ml(data: _Data, X: np.ndarray) -> _Fit | None:
    """Maximum-likelihood fit; None when it does not converge or signals separation.

    A design fitted before on the same data returns the same fit (the reduced model of one
    likelihood-ratio test is often the full model of another).
    """
    key = (X.shape, X.tobytes())
    if key not in data.ml_fits:
        data.ml_fits[key] = _fit_ml_once(data, X)
    return data.ml_fits[key]


def _fit_ml_once(data: _Data, X: np.ndarray) -> _Fit | None:
    with np.errstate(all="ignore"):
        try:
            res = fit_logit(X, data.k, data.n, max_iter=100)
        except (np.linalg.LinAlgError, ValueError):
            return None
    if not res.converged or not np.all(np.isfinite(res.params)):
        return None
    beta = np.asarray(res.params, float)
    try:
        # the inverse information at the estimate
        cov = _fisher_cov(X, data.n, beta)
    except np.linalg.LinAlgError:
        return None
    return _Fit(beta, cov, float(res.loglik), False)


def _fisher_cov(X: np.ndarray, w: np.ndarray, beta: np.ndarray) -> np.ndarray:
    p = 1.0 / (1.0 + np.exp(-(X @ beta)))
    info = (X * (w * p * (1 - p))[:, None]).T @ X
    return np.linalg.inv(info)


def _fit_firth(data: _Data, X: np.ndarray) -> _Fit | None:
    Xr, yr, wr = data.rows(X)
    # firthmodels' default tolerance (1e-4 on the score and the step) leaves the J50s off by ~1e-4 N·s
    # (its iteration converges linearly); the tightest tolerance that converges is used
    # (extreme coefficients put a floor of ~1e-8 under the score).
    for tol in FIRTH_TOLERANCES:
        model = FirthLogisticRegression(backend="numpy", fit_intercept=False, max_iter=200, gtol=tol, xtol=tol)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                model.fit(Xr, yr, sample_weight=wr)
            except (ValueError, np.linalg.LinAlgError):
                return None
        if model.converged_:
            break
    else:
        return None
    beta = np.asarray(model.coef_, float)
    try:
        cov = _fisher_cov(Xr, wr, beta)
    except np.linalg.LinAlgError:
        return None
    return _Fit(beta, cov, float(model.loglik_), True, model)


def _lr_test(data: _Data, X: np.ndarray, fit: _Fit, idx: int) -> tuple[float, float]:
    """LR statistic and p-value (1 df) for coefficient ``idx`` = 0 in the model ``fit``."""
    if fit.firth:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit.model.lrt(idx)
            for tol in FIRTH_TOLERANCES:   # the constrained fit may need a looser tolerance
                if tol > fit.model.gtol and not np.isfinite(fit.model.lrt_pvalues_[idx]):
                    fit.model.gtol = fit.model.xtol = tol
                    fit.model.lrt(idx)
        p = float(fit.model.lrt_pvalues_[idx])
        return (float(_st.chi2.isf(p, 1)) if np.isfinite(p) else math.nan), p
    reduced = _fit_ml(data, np.delete(X, idx, axis=1))
    if reduced is None:
        return math.nan, math.nan
    stat = max(0.0, 2.0 * (fit.loglik - reduced.loglik))
    # scipy.stats.chi2.sf(stat, 1) is this function behind argument checks (the same value, also at 0)
    return stat, float(_chdtrc(1, stat))


def _separated(data: _Data, X: np.ndarray) -> bool:
    # No linear program needed when the groups with both outcomes span the design: any
    # direction keeping every survival on one side and every fall on the other is then 0
    # on all of them, so it is 0 (Konis' program has the single solution 0: not separated).
    mixed = (data.k > 0) & (data.k < data.n)
    if mixed.sum() >= X.shape[1] and np.linalg.matrix_rank(X[mixed]) == X.shape[1]:
        return False
    Xr, yr, _ = data.rows(X)
    try:
        return bool(detect_separation(Xr, yr, fit_intercept=False).separation)
    except np.linalg.LinAlgError:
        return False


def _side_params(k: int, side_b: bool):
    """Row vectors A, B with intercept = A @ beta, slope = B @ beta (standardised impulse).

    The duration term, when present, is 0 at the reference duration and drops out.
    """
    A, B = np.zeros(k), np.zeros(k)
    A[0], B[1] = 1.0, 1.0
    if side_b:
        A[2] = 1.0
    return A, B


def _tolerance(fit: _Fit, data: _Data, A, B, p: float, confidence: float):
    """J_p on the impulse scale with its Fieller interval; (nan, nan, nan, reason) if undefined."""
    alpha, beta = float(A @ fit.beta), float(B @ fit.beta)
    if not beta < 0:
        return math.nan, math.nan, math.nan, "survival does not fall with impulse (slope >= 0): no tolerance"
    logit = math.log(p / (1 - p))
    jp = data.mu + data.sd * (logit - alpha) / beta
    label = f"J{round(p * 100)}"
    if jp <= 0:
        return math.nan, math.nan, math.nan, f"fitted {label} is below zero impulse ({jp:.3g} N·s): not given"
    M = np.vstack([A, B])
    cov2 = M @ fit.cov @ M.T
    lo, hi = fieller_interval(p, alpha, beta, cov2, confidence)
    note = ""
    if math.isnan(lo):
        note = f"{label} interval unbounded (Fieller: slope not clearly below zero)"
    else:
        lo, hi = data.mu + data.sd * lo, data.mu + data.sd * hi
        if lo < 0:
            lo, note = 0.0, f"{label} interval lower bound clipped to 0 N·s"
    return jp, lo, hi, note


def _log_j50_gradient(fit: _Fit, data: _Data, A, B) -> tuple[float, np.ndarray]:
    alpha, beta = float(A @ fit.beta), float(B @ fit.beta)
    j = data.mu - data.sd * alpha / beta
    dj_dalpha = -data.sd / beta
    dj_dbeta = data.sd * alpha / beta**2
    return j, (dj_dalpha * A + dj_dbeta * B) / j


def _empty_row(kind, fixed, direction, a, b) -> dict:
    row = {c: math.nan for c in PUSH_MODEL_COLUMNS}
    row.update(kind=kind, fixed=fixed, direction=direction, a=a, b=b, reason_a="", reason_b="", reason="",
               ratio_method=RATIO_METHOD, test="", model="", method="", separation=False,
               duration_term=False, slopes_differ=False)
    return row


def _bracket_reason(side: str, n: int, k: int, lo: float, hi: float) -> str:
    rng = f"{lo:g}-{hi:g} N·s" if lo != hi else f"{lo:g} N·s"
    if k == n:
        return f"{side} did not fall at any tested impulse ({rng}): its J50 lies above the tested range and is the model's extrapolation"
    if k == 0:
        return f"{side} fell at every tested impulse ({rng}): its J50 lies below the tested range and is the model's extrapolation"
    return ""


def compare_pair(df: pd.DataFrame, side_col: str, a: str, b: str, *, kind: str = "controllers", fixed: str = "",
                 direction: str = "", confidence: float = CONFIDENCE) -> dict:
    """Fit the push comparison model to the run trials of sides ``a`` and ``b`` in ``df``.

    ``df`` holds prepared push rows (``impulse_ns``, ``duration_ms``, ``fell`` and the
    ``side_col`` column) of one direction. Returns one row with ``PUSH_MODEL_COLUMNS``
    (see the module docstring); ``ratio`` is J50_a / J50_b.
    """
    row = _empty_row(kind, fixed, direction, a, b)
    # NumPy arrays once (this runs for every pair): the same selection as the pandas masks
    side, fell = df[side_col].to_numpy(object), df["fell"].to_numpy(object)
    impulse = df["impulse_ns"].to_numpy(float)
    keep = ((side == a) | (side == b)) & ~pd.isna(fell) & ~np.isnan(impulse)
    is_b = side[keep] == b
    impulse = impulse[keep]
    duration = df["duration_ms"].to_numpy(float)[keep]
    ok = ~fell[keep].astype(bool)
    for side, mine in (("a", ~is_b), ("b", is_b)):
        row[f"n_{side}"] = int(mine.sum())
        row[f"successes_{side}"] = int(ok[mine].sum())
        if mine.any():
            row[f"impulse_min_{side}"] = float(impulse[mine].min())
            row[f"impulse_max_{side}"] = float(impulse[mine].max())
    if row["n_a"] == 0 or row["n_b"] == 0:
        row["reason"] = "a side has no push trials run in this direction"
        return row
    for side, name in (("a", a), ("b", b)):
        row[f"reason_{side}"] = _bracket_reason(name, row[f"n_{side}"], row[f"successes_{side}"],
                                                row[f"impulse_min_{side}"], row[f"impulse_max_{side}"])
    total_k, total_n = row["successes_a"] + row["successes_b"], row["n_a"] + row["n_b"]
    if total_k in (0, total_n):
        row["reason"] = ("no push was survived" if total_k == 0 else "no fall in either side") + \
            ": no survival curve to compare"
        return row
    data = _Data(impulse, duration, is_b, ok)
    if np.unique(data.J).size < 2:
        row["reason"] = "fewer than two impulses tested: survival cannot be related to impulse"
        return row
    X1 = data.design(False, False)
    if np.linalg.matrix_rank(X1) < X1.shape[1]:
        row["reason"] = "the sides were tested at impulses that do not allow a common curve (rank deficient)"
        return row

    separated = _separated(data, X1)
    fit = None if separated else _fit_ml(data, X1)
    firth = fit is None
    if firth:
        fit = _fit_firth(data, X1)
        if fit is None:
            row["reason"] = "neither the maximum-likelihood nor the Firth fit converged"
            return row
    fitter = _fit_firth if firth else _fit_ml
    row["method"] = FIRTH + (" (separation)" if separated else " (maximum likelihood did not converge)") \
        if firth else ML
    row["separation"] = separated

    # Duration term: only where duration varies independently of impulse, kept if the LR test says so.
    duration = False
    Xd = data.design(True, False)
    if np.unique(data.T).size > 1 and np.linalg.matrix_rank(Xd) == Xd.shape[1]:
        fd = fitter(data, Xd)
        if fd is not None and (firth or not _separated(data, Xd)):
            _, row["duration_p"] = _lr_test(data, Xd, fd, 3)
            duration = bool(row["duration_p"] < ALPHA_TERM)
            if duration:
                fit, X1 = fd, Xd
    row["duration_term"] = duration
    row["reference_duration_ms"] = data.t_ref if duration else math.nan

    # The side effect: LR test of g = 0 in the main model (with duration if kept).
    row["lr_statistic"], row["p_value"] = _lr_test(data, X1, fit, 2)
    row["test"] = PENALISED_LR_TEST if firth else LR_TEST

    # Interaction (separate slopes): a check of the common slope, never used for the estimates.
    X2 = data.design(duration, True)
    if np.linalg.matrix_rank(X2) == X2.shape[1]:
        f2 = fitter(data, X2)
        if f2 is not None and (firth or not _separated(data, X2)):
            _, row["interaction_p"] = _lr_test(data, X2, f2, X2.shape[1] - 1)
    row["slopes_differ"] = bool(row["interaction_p"] < ALPHA_TERM)
    row["model"] = "impulse + side" + (" + duration" if duration else "") + " (common slope)"

    grads = {}
    for side, is_b in (("a", False), ("b", True)):
        name = a if side == "a" else b
        A, B = _side_params(len(fit.beta), is_b)
        notes = [row[f"reason_{side}"]] if row[f"reason_{side}"] else []
        for p, key in ((0.5, "j50"), (0.9, "j90")):
            jp, lo, hi, note = _tolerance(fit, data, A, B, p, confidence)
            row[f"{key}_{side}"], row[f"{key}_{side}_low"], row[f"{key}_{side}_high"] = jp, lo, hi
            if note and f"{name}: {note}" not in notes:
                notes.append(f"{name}: {note}")
        j50 = row[f"j50_{side}"]
        tested = f"{row[f'impulse_min_{side}']:g}-{row[f'impulse_max_{side}']:g} N·s"
        if not np.isfinite(j50) and not row[f"reason_{side}"]:
            notes.append(f"{name}: no J50; tested impulses {tested}")
        if np.isfinite(j50) and not row[f"reason_{side}"] and \
                not (row[f"impulse_min_{side}"] <= j50 <= row[f"impulse_max_{side}"]):
            notes.append(f"{name}: J50 extrapolated beyond the tested impulses ({tested})")
        row[f"reason_{side}"] = "; ".join(notes)
        if np.isfinite(j50):
            grads[side] = _log_j50_gradient(fit, data, A, B)
    if len(grads) == 2:
        (ja, ga), (jb, gb) = grads["a"], grads["b"]
        g = ga - gb
        se = math.sqrt(max(float(g @ fit.cov @ g), 0.0))
        zq = z_value(confidence)
        row["ratio"] = ja / jb
        row["ratio_low"], row["ratio_high"] = ja / jb * math.exp(-zq * se), ja / jb * math.exp(zq * se)
    else:
        row["reason"] = "J50 ratio undefined: a J50 could not be estimated"
    if row["slopes_differ"]:
        row["reason"] = "; ".join(filter(None, [row["reason"], (
            f"the survival curves' slopes differ (interaction p = {row['interaction_p']:.2g}): the J50 ratio "
            "summarises a difference that changes with impulse")]))
    return row


def push_model_comparisons(records: pd.DataFrame, confidence: float = CONFIDENCE) -> pd.DataFrame:
    """The push comparison model for every pair of sides, per direction.

    Rows of kind ``controllers`` compare every pair of controllers within one source
    (``fixed`` = the source); rows of kind ``sim_vs_hardware`` compare each controller's
    hardware trials (side a) with its simulated trials (side b; ``fixed`` = controller).
    Only run trials (status done) enter; trials the stop rule skipped are not failures.
    """
    df = prepare(records, "push")
    # only the columns the model reads: every group below copies what it keeps
    run = df.loc[(df["status"] == RUN) & df["fell"].notna() & df["impulse_ns"].notna(),
                 ["controller", "source", "direction", "impulse_ns", "duration_ms", "fell"]]
    # plain object columns: every pair selects its sides by these labels, and comparing Python
    # strings is far cheaper than iterating an Arrow string column once per pair
    run = run.astype({"controller": object, "source": object, "direction": object, "fell": object})
    rows = []
    for (src, direction), grp in run.groupby(["source", "direction"], sort=True):
        for a, b in combinations(sorted(grp["controller"].unique()), 2):
            rows.append(compare_pair(grp, "controller", a, b, kind="controllers", fixed=src,
                                     direction=direction, confidence=confidence))
    for (ctrl, direction), grp in run.groupby(["controller", "direction"], sort=True):
        if {"hardware", "sim"} <= set(grp["source"]):
            rows.append(compare_pair(grp, "source", "hardware", "sim", kind="sim_vs_hardware", fixed=ctrl,
                                     direction=direction, confidence=confidence))
    return pd.DataFrame(rows, columns=PUSH_MODEL_COLUMNS)


__all__ = [
    "FIRTH",
    "LR_TEST",
    "ML",
    "PENALISED_LR_TEST",
    "PUSH_MODEL_COLUMNS",
    "RATIO_METHOD",
    "compare_pair",
    "push_model_comparisons",
]
