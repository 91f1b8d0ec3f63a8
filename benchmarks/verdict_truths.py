"""Designed truths for calibrating the verdict: two-controller campaigns whose real effects are known.

A :class:`Truth` gives each of two controllers a true model of every test of the shipped
protocols (``protocols/push.yaml``, ``rotation.yaml``, ``velocity.yaml``, ``energy.yaml``):

- push: survival P(J) = 1 / (1 + exp(beta * (log J - log J50))) per direction (a
  controller that withstands f times another's impulse does so at every level of
  survival), with the paper's procedure (the protocol's grid of forces and durations, 5
  trials per condition, stop at the first failure: the rest of the condition is
  ``not_run``). A truth marked ``robustness`` draws its curves logistic in J itself
  instead (slope beta / J50 at J50), which the verdict's model does not assume;
- rotation: the signed angular error of a trial ~ Normal(mean, sd) per duration, the
  lateral drift max(0, Normal(mean, sd)) (a foot inside the circle is 0 m);
- velocity: the trial's mean velocity ~ Normal(mean, sd) over the commanded 10 s;
- energy: the trial's positive work per metre ~ Normal(mean, sd), on the same walks.

:func:`campaign_records` draws one replicate campaign as the records table the report
reads (the columns of :func:`sawbench.records.load_records`), trial by trial in the
schedule :func:`sawbench.campaign.schedule.build_schedule` plans from the protocols;
:func:`true_effect` gives the true value of a verdict row's effect, computed from the
truth's definitions (closed forms; a seeded Monte Carlo of a million draws for the
Hodges-Lehmann shift), never from the replicates.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats
from scipy.special import expit

from sawbench.campaign.schedule import build_schedule
from sawbench.protocols import load_protocol

REPO = Path(__file__).resolve().parents[1]
PROTOCOLS = ("push", "rotation", "velocity", "energy")
G = 9.80665
CONTROLLERS = ("a", "b")


@dataclass(frozen=True)
class Side:
    """The true behaviour of one controller on every test."""

    #: direction -> (J50 in N·s, beta: the slope of the logit in log J)
    push: dict = field(default_factory=lambda: {"+x": (62.0, 7.4), "-x": (55.0, 6.6), "+y": (48.0, 6.7),
                                                "-y": (48.0, 6.7)})
    #: "log": logistic in log J (the truths' curves); "linear": logistic in J (a robustness check)
    push_shape: str = "log"
    #: duration (s) -> (mean signed angular error deg, sd deg)
    rotation_error: dict = field(default_factory=lambda: {1.0: (2.0, 2.0), 5.0: (4.0, 3.0), 30.0: (10.0, 6.0)})
    #: duration (s) -> (mean, sd) of the normal whose positive part is the drift (m)
    rotation_drift: dict = field(default_factory=lambda: {1.0: (0.02, 0.03), 5.0: (0.06, 0.04),
                                                          30.0: (0.20, 0.08)})
    velocity: tuple = (0.96, 0.03)   # mean velocity m/s, sd
    energy: tuple = (180.0, 12.0)    # J/m, sd
    mass_kg: float = 48.0


@dataclass(frozen=True)
class Truth:
    """Two controllers' true behaviour; ``name`` says what differs."""

    name: str
    a: Side
    b: Side
    #: a check of the verdict under a truth its model does not assume (reported apart)
    robustness: bool = False

    def side(self, controller: str) -> Side:
        return self.a if controller == "a" else self.b


BASE = Side()


def _shift_push(side: Side, direction: str, factor: float) -> Side:
    """``side`` with its impulse axis stretched by ``factor`` in ``direction`` (J50 times factor)."""
    push = dict(side.push)
    j50, beta = push[direction]
    push[direction] = (j50 * factor, beta)
    return replace(side, push=push)


def truths() -> dict[str, Truth]:
    """The designed truths, by name: one without any difference, and ones with known effects."""
    b_effects = replace(
        _shift_push(_shift_push(BASE, "+x", 1.0 / 1.35), "-y", 1.0 / 1.25),
        rotation_error={1.0: (2.0, 2.0), 5.0: (8.0, 3.0), 30.0: (16.0, 6.0)},
        rotation_drift={1.0: (0.02, 0.03), 5.0: (0.12, 0.04), 30.0: (0.32, 0.08)},
        velocity=(0.88, 0.03), energy=(150.0, 12.0))
    steep = replace(BASE, push={d: (j50, 2.5 * beta) for d, (j50, beta) in BASE.push.items()})
    small = replace(_shift_push(BASE, "+x", 1.0 / 1.1), rotation_error={1.0: (2.0, 2.0), 5.0: (5.0, 3.0),
                                                                          30.0: (12.0, 6.0)},
                    velocity=(0.94, 0.03), energy=(172.0, 12.0))
    linear = replace(BASE, push_shape="linear")
    return {
        "no_difference": Truth("no_difference", BASE, BASE),
        "no_difference_steep": Truth("no_difference_steep", steep, steep),
        "effects": Truth("effects", BASE, b_effects),
        "small_effects": Truth("small_effects", BASE, small),
        "no_difference_linear_curves": Truth("no_difference_linear_curves", linear, linear, robustness=True),
        "effects_linear_curves": Truth("effects_linear_curves", linear, replace(b_effects, push_shape="linear"),
                                       robustness=True),
    }


@lru_cache(maxsize=4)
def schedule_frame(seed: int = 0) -> pd.DataFrame:
    """The shipped protocols planned for controllers a and b: one row per planned trial, in run order."""
    protos = [load_protocol(REPO / "protocols" / f"{name}.yaml") for name in PROTOCOLS]
    trials = build_schedule(protos, list(CONTROLLERS), seed=seed)
    df = pd.DataFrame([{k: getattr(t, k) for k in (
        "order", "trial_id", "test", "protocol", "controller", "repeat", "condition_id", "stop_rule", "direction",
        "force_n", "duration_ms", "omega_rad_s", "duration_s", "velocity_x_m_s", "velocity_y_m_s",
        "measures_energy")} for t in trials])
    df["impulse_ns"] = np.round(df["force_n"] * df["duration_ms"] / 1000.0, 4)
    return df


def survival(impulse_ns, j50: float, beta: float, shape: str = "log") -> np.ndarray:
    """P(survive) at ``impulse_ns``: 0.5 at J50, logistic in log J (or in J, slope beta / J50)."""
    J = np.asarray(impulse_ns, float)
    if shape == "linear":
        return expit(-beta / j50 * (J - j50))
    return expit(-beta * (np.log(J) - np.log(j50)))


def _push_outcomes(rng: np.random.Generator, push: pd.DataFrame, truth: Truth) -> tuple[np.ndarray, np.ndarray]:
    """(status, fell) per push row: each condition run in repeat order until its first fall."""
    p = np.empty(len(push))
    for ctrl in CONTROLLERS:
        side = truth.side(ctrl)
        for direction, (j50, beta) in side.push.items():
            sel = (push["controller"].to_numpy() == ctrl) & (push["direction"].to_numpy() == direction)
            p[sel] = survival(push["impulse_ns"].to_numpy()[sel], j50, beta, side.push_shape)
    fell = rng.random(len(push)) > p
    # stop at the first failure of each condition (rows are in run order, repeats consecutive)
    key = push["controller"].to_numpy(object) + "|" + push["condition_id"].to_numpy(object)
    codes = pd.factorize(key)[0]
    fell_before = pd.Series(fell.astype(int)).groupby(codes).cumsum().to_numpy() - fell.astype(int)
    run = fell_before == 0
    status = np.where(run, "done", "not_run")
    return status, np.where(run, fell, None)


def campaign_records(truth: Truth, rng: np.random.Generator, source: str = "sim",
                     campaign_id: str = "calibration") -> pd.DataFrame:
    """One replicate campaign of ``truth`` as a records table (see the module docstring)."""
    df = schedule_frame().copy()
    df["campaign_id"] = campaign_id
    df["source"] = source
    df["status"] = "done"
    for col in ("fell", "angle_error_deg", "drift_m", "distance_m", "positive_work_j", "robot_mass_kg",
                "work_definition"):
        df[col] = None
    push = df["test"] == "push"
    status, fell = _push_outcomes(rng, df[push], truth)
    df.loc[push, "status"] = status
    df.loc[push, "fell"] = fell
    for ctrl in CONTROLLERS:
        side = truth.side(ctrl)
        rot = (df["test"] == "rotation") & (df["controller"] == ctrl)
        for dur, (mean, sd) in side.rotation_error.items():
            sel = rot & (df["duration_s"] == dur)
            df.loc[sel, "angle_error_deg"] = (mean + sd * rng.standard_normal(sel.sum())) * 1.0
            dm, ds = side.rotation_drift[dur]
            df.loc[sel, "drift_m"] = np.maximum(0.0, dm + ds * rng.standard_normal(sel.sum()))
        walk = (df["test"] == "velocity") & (df["controller"] == ctrl)
        n = int(walk.sum())
        v = side.velocity[0] + side.velocity[1] * rng.standard_normal(n)
        dist = v * df.loc[walk, "duration_s"].to_numpy(float)
        df.loc[walk, "distance_m"] = dist
        jpm = side.energy[0] + side.energy[1] * rng.standard_normal(n)
        df.loc[walk, "positive_work_j"] = jpm * dist
        df.loc[walk, "robot_mass_kg"] = side.mass_kg
        df.loc[walk, "work_definition"] = "positive_per_joint"
    # the walks of the energy protocol are the velocity walks (share_velocity_walk): none of their own
    df = df[df["test"] != "energy"].reset_index(drop=True)
    for col in ("angle_error_deg", "drift_m", "distance_m", "positive_work_j", "robot_mass_kg"):
        df[col] = pd.to_numeric(df[col])
    return df


# -- the true effects --------------------------------------------------------------------------------


def _folded_mean(mean: float, sd: float) -> float:
    """E|X| for X ~ Normal(mean, sd)."""
    return sd * math.sqrt(2 / math.pi) * math.exp(-mean * mean / (2 * sd * sd)) + mean * (1 - 2 * stats.norm.cdf(-mean / sd))


def _positive_part_mean(mean: float, sd: float) -> float:
    """E max(0, X) for X ~ Normal(mean, sd)."""
    z = mean / sd
    return mean * stats.norm.cdf(z) + sd * stats.norm.pdf(z)


def _condition_expectations(truth_side: Side, push: pd.DataFrame, ctrl: str) -> tuple[float, float]:
    """Expected successes and trials run of one controller over its push conditions."""
    es = en = 0.0
    conds = push[(push["controller"] == ctrl) & (push["repeat"] == 1)]
    reps = int(push["repeat"].max())
    for r in conds.itertuples(index=False):
        j50, beta = truth_side.push[r.direction]
        p = float(survival(r.impulse_ns, j50, beta, truth_side.push_shape))
        trials = sum(p ** t for t in range(reps))                  # E[N]: trial t+1 runs if the first t survived
        en += trials
        es += trials - (1 - p ** reps)                              # every run trial survives but a first fall
    return es, en


@lru_cache(maxsize=64)
def _hl_shift(ma: float, sa: float, mb: float, sb: float, folded: bool) -> float:
    """The Hodges-Lehmann estimand: the median of X - Y (|X| and |Y| when ``folded``), by seeded Monte Carlo."""
    if (ma, sa) == (mb, sb):
        return 0.0  # the same distribution: the shift is 0 exactly
    rng = np.random.default_rng(20261225)
    x = ma + sa * rng.standard_normal(1_000_000)
    y = mb + sb * rng.standard_normal(1_000_000)
    if folded:
        x, y = np.abs(x), np.abs(y)
    return float(np.median(x - y))


def true_effect(truth: Truth, metric: str, group: str, command_m_s: float = 1.0) -> float:
    """The true value of a verdict row's effect (a minus b; the ratio a / b for impulse tolerance).

    NaN for a metric this truth does not define.
    """
    a, b = truth.a, truth.b
    if metric == "push_impulse_tolerance":
        return a.push[group][0] / b.push[group][0]
    if metric == "push_success":
        push = schedule_frame()
        push = push[push["test"] == "push"]
        (sa, na), (sb, nb) = _condition_expectations(a, push, "a"), _condition_expectations(b, push, "b")
        return sa / na - sb / nb
    dur = _duration(group)
    if metric in ("rotation_abs_error_deg",):
        return _folded_mean(*a.rotation_error[dur]) - _folded_mean(*b.rotation_error[dur])
    if metric == "rotation_median_abs_error_deg":
        return _hl_shift(*a.rotation_error[dur], *b.rotation_error[dur], True)
    if metric == "rotation_drift_m":
        return _positive_part_mean(*a.rotation_drift[dur]) - _positive_part_mean(*b.rotation_drift[dur])
    if metric in ("velocity_abs_error_m_s",):
        return (_folded_mean(a.velocity[0] - command_m_s, a.velocity[1])
                - _folded_mean(b.velocity[0] - command_m_s, b.velocity[1]))
    if metric == "velocity_m_s":  # the distance of the mean velocity from the command
        return abs(a.velocity[0] - command_m_s) - abs(b.velocity[0] - command_m_s)
    if metric == "energy_j_per_m":
        return a.energy[0] - b.energy[0]
    if metric == "cost_of_transport":
        return a.energy[0] / (a.mass_kg * G) - b.energy[0] / (b.mass_kg * G)
    return math.nan


def _duration(group: str) -> float:
    text = str(group).split(" x ")[-1].strip()
    try:
        return float(text.rstrip("s").strip())
    except ValueError:
        return math.nan


def true_better(truth: Truth, metric: str, group: str, lower_is_better: bool) -> str | None:
    """The truly better controller of a row ("a", "b", or None when they are equal)."""
    eff = true_effect(truth, metric, group)
    null = 1.0 if metric == "push_impulse_tolerance" else 0.0
    if math.isnan(eff) or abs(eff - null) < 1e-9:
        return None
    a_higher = eff > null
    return ("b" if a_higher else "a") if lower_is_better else ("a" if a_higher else "b")
