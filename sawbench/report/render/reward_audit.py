"""The reward audit in the report: the Table I terms each controller earns, per phase.

The audit is computed from the traces of simulated trials when the report is built
(:func:`audit_campaign`; one trace costs a few tens of milliseconds), not stored at
simulate time: the traces are the record, and the audit is a pure function of them and of
the RewardSpec, so a changed spec re-audits old campaigns. ``sawbench trace CAMPAIGN TRIAL
--reward`` prints the audit of one trial. See docs/reward.md ("Reward audit").
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import pandas as pd

from sawbench.errors import SawbenchError
from sawbench.reward.audit import MISSING_INPUTS, PHASES, audit_rows, audit_trace
from sawbench.reward.spec import RewardSpec, paper_reward_spec

#: Columns of :func:`audit_campaign`'s frame.
AUDIT_COLUMNS = ["campaign_id", "trial_id", "controller", "test", "phase", "steps", "term", "mean", "weighted"]
#: Column order of the per-controller tables (``trial`` is the whole trial).
TABLE_PHASES = ("trial",) + PHASES


def audit_trial(campaign_dir: str | Path, trial_id: str, spec: Optional[RewardSpec] = None) -> dict:
    """The audit (:func:`sawbench.reward.audit.audit_trace`) of one simulated trial of a campaign,
    with the after-push phase as long as the trial's protocol's recovery window."""
    from sawbench.campaign import load_campaign
    from sawbench.sim.trace import load_trial_trace

    campaign = load_campaign(campaign_dir)
    trial = campaign.trial(trial_id)
    tr = load_trial_trace(campaign_dir, trial_id)
    return audit_trace(tr.columns, tr.meta, spec=spec, where=str(tr.path), targets=robot_targets(tr.meta),
                       recovery_window_s=_recovery_window(campaign, trial))


_TARGETS: dict = {}


def robot_targets(meta: dict):
    """The base height of the standing pose and the drives' torque limits of the trace's robot
    (so the torque term is audited), or None when the robot cannot be built here."""
    from sawbench.errors import SawbenchError as _Error
    from sawbench.reward import RewardTargets
    from sawbench.sim.robot import SimRobot

    name = meta.get("robot")
    if name not in _TARGETS:
        try:
            robot = SimRobot.from_profile(name)
        except (_Error, TypeError):
            _TARGETS[name] = None
            return None
        lim = robot.torque_limits
        robot.reset(0, noise=False)
        _TARGETS[name] = RewardTargets(base_height_m=float(robot.data.xpos[robot.base_id, 2]), feet_pos_m=np.zeros((2, 3)),
                                       torque_max_nm=np.maximum(np.abs(lim.low_nm), np.abs(lim.high_nm)))
    return _TARGETS[name]


def _recovery_window(campaign, trial) -> Optional[float]:
    window = getattr(campaign.protocol_of(trial), "recovery_window_s", None)
    return None if window is None else float(window)


def audit_campaign(campaign_dir: str | Path, spec: Optional[RewardSpec] = None) -> pd.DataFrame:
    """Long-form audit of every traced trial of a campaign (:data:`AUDIT_COLUMNS`).

    One row per trial, phase (``trial`` for the whole trial, then the phases the trial has)
    and term (``total``: the weighted sum of the terms the trace gives); ``mean`` is the
    term's mean over the phase's steps (``NaN`` for a term the trace cannot give),
    ``weighted`` the mean times the term's weight.
    """
    from sawbench.campaign import load_campaign
    from sawbench.sim.trace import read_trace, trace_path

    spec = spec or paper_reward_spec()
    campaign = load_campaign(campaign_dir)
    rows = []
    for trial in campaign.schedule:
        path = trace_path(campaign.path, trial.trial_id)
        if not path.is_file():
            continue
        tr = read_trace(path)
        audit = audit_trace(tr.columns, tr.meta, spec=spec, where=str(path), targets=robot_targets(tr.meta),
                            recovery_window_s=_recovery_window(campaign, trial))
        audit["controller"] = audit["controller"] or trial.controller
        rows += [{"campaign_id": campaign.campaign_id, **r} for r in audit_rows(audit)]
    frame = pd.DataFrame(rows, columns=AUDIT_COLUMNS)
    return frame.astype({"mean": float, "weighted": float})


def controller_tables(audit: pd.DataFrame, spec: Optional[RewardSpec] = None) -> dict[str, pd.DataFrame]:
    """Per controller: one row per term (and ``total``), one column per phase, the mean over
    every step of that phase in all its trials (trials weighted by their steps)."""
    spec = spec or paper_reward_spec()
    order = list(spec.used_terms()) + ["total"]
    out = {}
    for ctrl, part in audit.groupby("controller", sort=True):
        part = part.assign(_w=part["steps"] * part["mean"])
        sums = part.groupby(["term", "phase"]).agg(w=("_w", "sum"), steps=("steps", "sum"), n=("mean", "count"))
        means = (sums["w"] / sums["steps"]).where(sums["n"] > 0).unstack("phase")
        table = means.reindex(index=order, columns=list(TABLE_PHASES))
        steps = part[part["term"] == "total"].groupby("phase")["steps"].sum().reindex(list(TABLE_PHASES))
        table.loc["steps"] = steps.to_numpy(dtype=float)
        out[str(ctrl)] = table
    return out


def reward_audit_section(records: pd.DataFrame, campaign_dirs: dict[str, Path],
                         spec: Optional[RewardSpec] = None) -> dict:
    """The report's reward-audit section: ``{"tables": [{"controller", "header", "rows"}],
    "trials": n, "weights": {...}, "missing": {...}, "problems": [...]}`` (``trials`` 0: no traced
    trial; ``problems``: campaigns whose traces could not be audited, with the error)."""
    empty = {"tables": [], "trials": 0, "weights": {}, "missing": {}, "problems": []}
    if records.empty or "source" not in records or not campaign_dirs:
        return empty
    spec = spec or paper_reward_spec()
    frames, problems = [], []
    for folder in campaign_dirs.values():
        if not (Path(folder) / "traces").is_dir():
            continue
        try:
            frames.append(audit_campaign(folder, spec))
        except SawbenchError as exc:   # an unreadable trace: the rest of the report still builds
            problems.append(str(exc))
    frames = [f for f in frames if len(f)]
    if not frames:
        return {**empty, "problems": problems}
    audit = pd.concat(frames, ignore_index=True)
    tables = []
    for ctrl, table in controller_tables(audit, spec).items():
        cols = [p for p in TABLE_PHASES if table[p].notna().any()]
        rows = []
        for term, values in table[cols].iterrows():
            cells = [("" if not np.isfinite(v) else f"{int(v)}") if term == "steps" else
                     ("—" if not np.isfinite(v) else f"{v:.3f}") for v in values]
            rows.append([term.replace("_", " ")] + cells)
        tables.append({"controller": ctrl, "header": ["term"] + [c.replace("_", " ") for c in cols], "rows": rows})
    missing = dict(MISSING_INPUTS)   # the torque term is audited against the robot's drive limits
    return {"tables": tables, "trials": int(len(audit[["campaign_id", "trial_id"]].drop_duplicates())),
            "weights": {k: t.weight for k, t in spec.used_terms().items()},
            "missing": {k: v for k, v in missing.items() if k in spec.used_terms()}, "problems": problems}


def format_audit(audit: dict) -> list[str]:
    """The audit of one trial as text lines: a term × phase table, then the terms left out."""
    phases = [("trial", audit["trial"])] + [(p, s) for p, s in audit["phases"].items() if s["steps"]]
    width = max(len(t) for t in list(audit["weights"]) + ["total"]) + 2
    head = f"{'term':<{width}}{'weight':>8}" + "".join(f"{p.replace('_', ' '):>12}" for p, _ in phases)
    lines = [f"reward audit of {audit['trial_id']} ({audit['controller']}, {audit['test']}, reward "
             f"{audit['reward']}, dt {audit['dt_s']:g} s)", head]

    def cell(v):
        return f"{'—':>12}" if v is None else f"{v:>12.3f}"

    for term, weight in audit["weights"].items():
        lines.append(f"{term:<{width}}{weight:>8g}" + "".join(cell(s["terms"][term]) for _, s in phases))
    lines.append(f"{'total':<{width}}{'':>8}" + "".join(cell(s["total"]) for _, s in phases))
    lines.append(f"{'seconds':<{width}}{'':>8}" + "".join(f"{s['duration_s']:>12.2f}" for _, s in phases))
    lines.append(f"base height target {audit['base_height_target_m']:.3f} m ({audit['base_height_target_from']})")
    if "replay_matches_trace" in audit:
        same = "the same trial" if audit["replay_matches_trace"] else "NOT the stored trial"
        lines.append(f"from the physics: the trial run again ended {audit['replay_end_gap_m'] * 1000:.3g} mm from "
                     f"where its trace ends ({same})")
    for term, reason in audit["missing"].items():
        lines.append(f"  {term}: not computed, {reason}")
    return lines
