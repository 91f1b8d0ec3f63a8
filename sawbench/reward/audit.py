"""The reward audit: what a simulated trial earns of each Table I term, per trial and per phase.

A trial's trace (``traces/<trial_id>.parquet``, layout in docs/simulate.md) has full-state
rows at a fixed period plus event rows in between and motor-only rows inside energy windows.
:func:`audit_trace` resamples the full-state rows to a uniform grid (``full_rows_every_s`` of the
trace's metadata: the control period, or a multiple of it for controllers faster than
100 Hz; :func:`control_rows`), builds a :class:`~sawbench.reward.state.RewardState` from them with the
:mod:`~sawbench.reward.history` series functions, evaluates the RewardSpec and averages
each term over the trial and over each phase:

- ``standing``: zero command and not after a push;
- ``walking``: a linear command (``c_x`` or ``c_y`` non-zero) with no yaw command;
- ``turning``: a yaw command (with or without a linear one);
- ``after_push``: from a push's onset until ``recovery_window_s`` after its release (the
  push protocol's window for a fall; this phase takes precedence over the other three).

Terms whose inputs a trace does not hold are ``None`` with a reason, never estimated
(:data:`MISSING_INPUTS`). This module reads the trace's columns and metadata as plain
mappings, so it does not depend on the simulator; ``sawbench.sim.trace.read_trace`` gives
both (``trace.columns``, ``trace.meta``).
"""
from __future__ import annotations

from typing import Any, Mapping, Optional

import numpy as np

from ..errors import ValidationError
from . import history as H
from . import quaternions as quat
from .spec import RewardSpec, compute_reward, paper_reward_spec
from .state import RewardState, RewardTargets

#: Phases of a trial, in report order.
PHASES = ("standing", "walking", "turning", "after_push")
#: Terms a trace cannot give, and why (the audit reports them as ``None``).
MISSING_INPUTS = {
    "feet_orientation": "the trace holds no feet orientation (only foot contacts)",
    "feet_position": "the trace holds no feet positions (only foot contacts)",
    "arm": "the trace does not mark which motors are arm joints and the robot has no arm targets",
    "action_difference": "the trace holds no actions (PD setpoints); joint positions are not actions",
}
#: Reason given for the torque term when no torque limits are known.
NO_TORQUE_LIMITS = "no torque limits given (pass RewardTargets with torque_max_nm)"
_BASE = ("base.qw", "base.qx", "base.qy", "base.qz")
_COMMAND = ("command.vx_m_s", "command.vy_m_s", "command.yaw_rate_rad_s")
_PUSH = ("push.fx_n", "push.fy_n", "push.fz_n")
#: The reward's control period (s): the recipes' 50 Hz, the rate the terms are defined at.
CONTROL_DT_S = 0.02
#: Two grid times closer than this (s) are the same sample.
_GRID_TOLERANCE_S = 1e-6


def _column(columns: Mapping[str, Any], name: str, where: str) -> np.ndarray:
    if name not in columns:
        raise ValidationError(f"{where}: trace column {name!r} is missing (layout in docs/simulate.md)")
    return np.asarray(columns[name], dtype=float)


def _period(columns: Mapping[str, Any], meta: Mapping[str, Any], full: np.ndarray, where: str) -> float:
    dt = meta.get("full_rows_every_s")
    if dt is None:
        t = _column(columns, "time_s", where)[full]
        steps = np.diff(t)
        steps = steps[steps > _GRID_TOLERANCE_S]
        if steps.size == 0:
            raise ValidationError(f"{where}: too few full-state rows to find the control period")
        dt = float(np.median(steps))
    dt = float(dt)
    if not dt > 0:
        raise ValidationError(f"{where}: metadata full_rows_every_s must be positive, got {dt}")
    return dt


def control_rows(columns: Mapping[str, Any], meta: Mapping[str, Any], where: str = "<trace>",
                 dt_s: Optional[float] = None) -> tuple[np.ndarray, float]:
    """``(row indices, dt)``: the trace resampled to a uniform grid ``t_0 + k·dt`` of its full-state rows.

    Each grid time takes the last full-state row at or before it (a row's values hold until
    the next row, as the trace layout defines), so event rows between grid times are read
    only when no grid row follows them, and motor-only rows (NaN state) never. ``dt`` is the
    trace's ``full_rows_every_s``; a grid time falls on a row wherever the rows are regular
    (a fast controller's row count restarts at each event, so there a row is up to ``dt``
    older than its grid time).
    """
    t = _column(columns, "time_s", where)
    full = np.flatnonzero(np.isfinite(_column(columns, "base.z_m", where)))
    if full.size == 0:
        return full, float(meta.get("full_rows_every_s") or 0.0)
    dt = _period(columns, meta, np.isin(np.arange(t.size), full), where) if dt_s is None else float(dt_s)
    tf = t[full]
    grid = tf[0] + dt * np.arange(int(np.floor((tf[-1] - tf[0]) / dt + _GRID_TOLERANCE_S / dt)) + 1)
    pick = np.searchsorted(tf, grid + _GRID_TOLERANCE_S, side="right") - 1
    return full[pick], dt


def feet_order(feet: list[str], where: str = "<trace>") -> list[str]:
    """The two feet as (left, right): by name when one says left and the other right, else as listed."""
    if len(feet) != 2:
        raise ValidationError(f"{where}: the reward needs exactly two feet, the trace has {len(feet)} ({feet})")
    left = [f for f in feet if "left" in f.lower() or f.lower().startswith("l")]
    right = [f for f in feet if "right" in f.lower() or f.lower().startswith("r")]
    if len(left) == 1 and len(right) == 1 and left != right:
        return [left[0], right[0]]
    return list(feet)


def push_intervals(columns: Mapping[str, Any], where: str = "<trace>") -> np.ndarray:
    """``(n, 2)`` onset and release times (s) of the pushes, from every row (not only the grid);
    a push still on at the end of the trace is released at its last row."""
    t = _column(columns, "time_s", where)
    if not all(c in columns for c in _PUSH):
        return np.zeros((0, 2))
    on = np.linalg.norm(np.column_stack([_column(columns, c, where) for c in _PUSH]), axis=1) > 0
    before = np.concatenate([[False], on[:-1]])
    after = np.concatenate([on[1:], [False]])
    onsets = np.flatnonzero(on & ~before)
    ends = np.flatnonzero(on & ~after) + 1   # the row where the force is back to zero
    release = t[np.minimum(ends, t.size - 1)]
    return np.column_stack([t[onsets], release]) if onsets.size else np.zeros((0, 2))


def phase_of_steps(command: np.ndarray, time_s: np.ndarray, pushes_s: np.ndarray,
                   recovery_window_s: float) -> np.ndarray:
    """The phase name of each step (:data:`PHASES`), from the command ``(T, 3)`` and the pushes
    ``(n, 2)`` (onset, release): after a push is from its onset to ``recovery_window_s`` after
    its release (the window in which the push protocol counts a fall)."""
    command = np.asarray(command, dtype=float)
    linear = np.any(command[:, :2] != 0, axis=1)
    yaw = command[:, 2] != 0
    out = np.where(yaw, "turning", np.where(linear, "walking", "standing")).astype(object)
    for t0, t1 in np.asarray(pushes_s, dtype=float).reshape(-1, 2):
        out[(time_s >= t0 - _GRID_TOLERANCE_S) & (time_s < t1 + recovery_window_s - _GRID_TOLERANCE_S)] = "after_push"
    return out


def trace_state(columns: Mapping[str, Any], meta: Mapping[str, Any], where: str = "<trace>",
                dt_s: Optional[float] = None):
    """``(state, time_s, dt, missing)``: the RewardState of the control-grid rows of a trace
    (the grid ``dt_s`` apart, or the trace's full-row period).

    Fields the trace does not hold (feet poses, arm, actions) are zero-sized or zero
    placeholders; ``missing`` names the terms that read them (:data:`MISSING_INPUTS`).
    """
    rows, dt = control_rows(columns, meta, where, dt_s)
    if rows.size == 0:
        raise ValidationError(f"{where}: the trace has no full-state rows")
    grid_time = _column(columns, "time_s", where)[rows[0]] + dt * np.arange(rows.size)

    def col(name):
        return _column(columns, name, where)[rows]

    q = np.column_stack([col(c) for c in _BASE])
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    command = np.column_stack([col(c) for c in _COMMAND])
    v_world = np.column_stack([col(c) for c in ("base.vx_m_s", "base.vy_m_s", "base.vz_m_s")])
    feet = feet_order(list(meta.get("feet") or []), where)
    contact = np.column_stack([col(f"{f}.contact") > 0.5 for f in feet])
    motors = list(meta.get("motors") or [])
    torque = (np.column_stack([col(f"{m}.torque_nm") for m in motors]) if motors else np.zeros((rows.size, 0)))
    touchdown, air = H.touchdown_series(contact, dt)
    n = rows.size
    state = RewardState(
        command=command, base_vel_xy=H.to_heading_frame(v_world[:, :2], q), base_quat=q,
        heading_target=H.heading_target(command[:, 2], dt, initial_heading=float(quat.yaw_of(q[0]))),
        base_height=col("base.z_m"), base_acc=H.acceleration_series(v_world, dt),
        time_since_single_contact=H.time_since_single_contact_series(contact, dt),
        feet_touchdown=touchdown, feet_air_time=air, feet_rpy=np.zeros((n, 2, 3)), feet_pos=np.zeros((n, 2, 3)),
        arm_qpos=np.zeros((n, 0)), action=np.zeros((n, 0)), prev_action=np.zeros((n, 0)), motor_torque=torque)
    return state, grid_time, dt, dict(MISSING_INPUTS)


def _mean(values: np.ndarray, mask: np.ndarray) -> Optional[float]:
    return float(np.mean(values[mask])) if mask.any() else None


def audit_trace(columns: Mapping[str, Any], meta: Mapping[str, Any], *, spec: Optional[RewardSpec] = None,
                targets: Optional[RewardTargets] = None, recovery_window_s: Optional[float] = None,
                where: str = "<trace>", dt_s: Optional[float] = CONTROL_DT_S) -> dict:
    """The reward audit of one trace: per-term means and the weighted total, per trial and per phase.

    ``columns``/``meta``: the trace's columns and metadata. ``spec``: the reward (Table I by
    default). ``targets``: the robot's targets; without them the base-height target is the
    base height of the trace's first row (the reset pose) and the torque term is ``None``.
    ``recovery_window_s``: how long the after-push phase lasts after the push's release
    (default: to the end of the trial). ``dt_s``: the grid the trace is read on, the reward's
    control period (:data:`CONTROL_DT_S`, the recipes' 50 Hz), so a trace's own row period does
    not change the sparse terms' means; None: the trace's full-row period. Returns a JSON-able
    dict, documented in docs/reward.md ("Reward audit").
    """
    spec = spec or paper_reward_spec()
    state, time_s, dt, missing = trace_state(columns, meta, where, dt_s)
    if targets is None:
        targets = RewardTargets(base_height_m=float(state.base_height[0]), torque_max_nm=1.0,
                                feet_pos_m=np.zeros((2, 3)))
        missing["torque"] = NO_TORQUE_LIMITS
        height_source = "first row of the trace (reset pose)"
    else:
        height_source = "targets"
    doc = audit_states(state, time_s, dt, push_intervals(columns, where), spec, targets, missing, recovery_window_s)
    return {"trial_id": meta.get("trial_id"), "test": meta.get("test"), "controller": meta.get("controller"),
            "robot": meta.get("robot"), "fell": meta.get("fell"), "source": "trace",
            "base_height_target_from": height_source, **doc}


def audit_states(state: RewardState, time_s: np.ndarray, dt: float, pushes_s: np.ndarray, spec: RewardSpec,
                 targets: RewardTargets, missing: Mapping[str, str], recovery_window_s: Optional[float]) -> dict:
    """The audit's numbers from reward states ``state`` (leading axis: the ``T`` samples at
    ``time_s``, ``dt`` apart) and the pushes ``(n, 2)`` (onset, release): per trial and per
    phase, each term's mean (None for the terms in ``missing``), weighted, and their total."""
    used = spec.used_terms()
    result = compute_reward(spec, state, targets)
    window = float(recovery_window_s) if recovery_window_s is not None else float("inf")
    phases = phase_of_steps(state.command, time_s, pushes_s, window)

    def summary(mask: np.ndarray) -> dict:
        terms = {name: (None if name in missing else _mean(result.terms[name], mask)) for name in used}
        weighted = {name: (None if v is None else used[name].weight * v) for name, v in terms.items()}
        have = [v for v in weighted.values() if v is not None]
        return {"steps": int(mask.sum()), "duration_s": float(mask.sum() * dt), "terms": terms,
                "weighted": weighted, "total": (float(sum(have)) if mask.any() else None)}

    everything = np.ones(np.asarray(time_s).size, dtype=bool)
    return {
        "reward": spec.name, "dt_s": dt, "base_height_target_m": targets.base_height_m,
        "recovery_window_s": (None if recovery_window_s is None else window),
        "weights": {name: term.weight for name, term in used.items()},
        "missing": {name: reason for name, reason in missing.items() if name in used},
        "missing_weight": float(sum(used[name].weight for name in missing if name in used)),
        "trial": summary(everything),
        "phases": {p: summary(phases == p) for p in PHASES},
    }


def audit_rows(audit: Mapping[str, Any]) -> list[dict]:
    """One audit as long-form rows: ``trial_id, controller, test, phase, term, mean, weighted``
    (``phase`` ``trial`` is the whole trial, ``term`` ``total`` the weighted sum)."""
    out = []
    for phase, s in [("trial", audit["trial"])] + list(audit["phases"].items()):
        if not s["steps"]:
            continue
        base = {"trial_id": audit["trial_id"], "controller": audit["controller"], "test": audit["test"],
                "phase": phase, "steps": s["steps"]}
        for name, v in s["terms"].items():
            out.append({**base, "term": name, "mean": v, "weighted": s["weighted"][name]})
        out.append({**base, "term": "total", "mean": s["total"], "weighted": s["total"]})
    return out
