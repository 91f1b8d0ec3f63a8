"""Torque limits of a robot's drives: the tightest of what the MJCF and the profile allow.

MuJoCo limits an actuator's effect three ways (the joint's ``actuatorfrcrange``, the
actuator's ``forcerange`` and its ``ctrlrange``) and a robot profile may add a fourth
(``actuation.torque_limit_nm``). :func:`torque_limits` works out, per actuator and side,
which of them binds; the drive laws (:mod:`sawbench.sim.drives`) clamp their command to
that, and the checker reports it.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np


class TorqueLimits:
    """The torque limit of each drive actuator: the tightest of four sources, and which one binds.

    MuJoCo limits an actuator three ways, and a robot profile may add a fourth:

    - ``actuatorfrcrange`` of the joint (when ``actfrclimited``): the joint-side actuator
      torque;
    - ``forcerange`` of the actuator (when ``forcelimited``): the actuator force, i.e. the
      joint-side torque divided by the gear;
    - ``ctrlrange`` of the actuator (when ``ctrllimited``) times the gear;
    - the profile's ``actuation.torque_limit_nm`` (joint side, symmetric).

    Drives command ``ctrl = τ / gear`` (plain motors: force = ctrl), so every source is
    expressed as a ``ctrl`` interval and the drive clamps its command to their
    intersection: what the drive reports as its torque is then what MuJoCo applies.
    ``ctrl_low``/``ctrl_high`` are that intersection, ``low_nm``/``high_nm`` the joint-side
    limits, ``low_source``/``high_source`` the sources that bind on each side (several
    joined by ``=`` when they agree, ``none`` when nothing limits).
    """

    def __init__(self, names: list[str], gear: np.ndarray, candidates: list[dict[str, tuple[float, float]]]):
        self.names = list(names)
        self.gear = np.asarray(gear, dtype=float)
        self.candidates = candidates
        n = len(self.names)
        self.ctrl_low = np.full(n, -np.inf)
        self.ctrl_high = np.full(n, np.inf)
        self.low_source: list[str] = []
        self.high_source: list[str] = []
        for i, cands in enumerate(candidates):
            if cands:
                self.ctrl_low[i] = max(lo for lo, _ in cands.values())
                self.ctrl_high[i] = min(hi for _, hi in cands.values())
            self.low_source.append("=".join(s for s, (lo, _) in cands.items() if lo == self.ctrl_low[i]) or "none")
            self.high_source.append("=".join(s for s, (_, hi) in cands.items() if hi == self.ctrl_high[i]) or "none")
        with np.errstate(invalid="ignore"):
            a, b = self.ctrl_low * self.gear, self.ctrl_high * self.gear
        a, b = np.where(np.isnan(a), -np.inf, a), np.where(np.isnan(b), np.inf, b)   # ±inf × 0 gear
        flipped = self.gear < 0
        self.low_nm = np.where(flipped, b, a)
        self.high_nm = np.where(flipped, a, b)
        # on a negative gear the low ctrl bound is the high torque bound
        self.low_nm_source = [h if f else lo for lo, h, f in zip(self.low_source, self.high_source, flipped)]
        self.high_nm_source = [lo if f else h for lo, h, f in zip(self.low_source, self.high_source, flipped)]

    def describe(self) -> list[str]:
        """One line per actuator: the joint-side limit and the source that binds (and the others)."""
        lines = []
        for i, name in enumerate(self.names):
            lo, hi = self.low_nm[i], self.high_nm[i]
            if math.isinf(lo) and math.isinf(hi):
                head = "no limit"
            elif self.low_nm_source[i] == self.high_nm_source[i] and math.isclose(-lo, hi, rel_tol=1e-12, abs_tol=0):
                head = f"±{hi:.4g} N·m from {self.high_nm_source[i]}"
            else:
                head = (f"{lo:.4g} N·m (from {self.low_nm_source[i]}) to {hi:.4g} N·m "
                        f"(from {self.high_nm_source[i]})")
            others = []
            for source, (clo, chi) in self.candidates[i].items():
                if source in self.low_source[i].split("=") + self.high_source[i].split("="):
                    continue
                t = sorted((clo * self.gear[i], chi * self.gear[i]))
                others.append(f"{source} {t[0]:.4g}..{t[1]:.4g}")
            tail = f"; looser: {', '.join(others)}" if others else ""
            lines.append(f"{name}: {head}{tail}")
        return lines


def torque_limits(model: mujoco.MjModel, actuator_ids, torque_limit_nm=None) -> TorqueLimits:
    """The :class:`TorqueLimits` of ``actuator_ids`` on ``model`` (and the profile's ``torque_limit_nm``)."""
    ids = np.asarray(actuator_ids, dtype=np.intp)
    gear = model.actuator_gear[ids, 0].copy()
    profile_limit = (None if torque_limit_nm is None
                     else np.broadcast_to(np.asarray(torque_limit_nm, float), (len(ids),)))
    candidates = []
    for k, a in enumerate(ids):
        g = float(gear[k])
        cands: dict[str, tuple[float, float]] = {}
        joint = int(model.actuator_trnid[a, 0])
        if model.jnt_actfrclimited[joint] and g != 0:
            lo, hi = sorted((float(model.jnt_actfrcrange[joint, 0]) / g, float(model.jnt_actfrcrange[joint, 1]) / g))
            cands["actuatorfrcrange"] = (lo, hi)
        if model.actuator_forcelimited[a]:
            cands["forcerange"] = (float(model.actuator_forcerange[a, 0]), float(model.actuator_forcerange[a, 1]))
        if model.actuator_ctrllimited[a]:
            cands["ctrlrange×gear"] = (float(model.actuator_ctrlrange[a, 0]), float(model.actuator_ctrlrange[a, 1]))
        if profile_limit is not None:
            lim = float(profile_limit[k]) / abs(g)
            cands["torque_limit_nm"] = (-lim, lim)
        candidates.append(cands)
    names = []
    for a in ids:
        act, joint = model.actuator(int(a)).name, model.joint(int(model.actuator_trnid[a, 0])).name
        names.append(act if act == joint else f"{act} (joint {joint})")
    return TorqueLimits(names, gear, candidates)
