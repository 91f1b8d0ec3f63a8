"""The reward audit from the physics: a simulated trial run again, its reward read at the control rate.

:func:`replay_audit` runs one simulated trial of a campaign again, exactly as ``sawbench
simulate`` ran it (the trial's seed, variation, robot and controller from its record; trials
are deterministic), and reads the robot at every 20 ms of simulated time (its first controller period ending at or
after each multiple of 20 ms; the recipes' 50 Hz,
:data:`~sawbench.reward.audit.CONTROL_DT_S`) the way the training environment does
(:mod:`sawbench.envs.state`): base, feet poses and contacts, arm joints, the drive's
torque, and the controller's last PD setpoints and command. Every term of the RewardSpec is
then computed, the torque term against the robot's drive limits; only the action
difference is left out for a controller that commands torques (it has no setpoints). The
audit document is :func:`sawbench.reward.audit.audit_states`'s, with ``source: physics`` and
``replay_matches_trace``: whether the run reached the stored trace's final base position
(to 1 mm), the check that it is the same trial.
"""
from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Optional

import numpy as np

from ..errors import SawbenchError, ValidationError
from ..reward import RewardSpec, RewardState, paper_reward_spec
from ..reward.audit import CONTROL_DT_S, audit_states
from ..sim.drives import TorqueDrive
from ..trials.trial import TestName
from .readings import feet_forces, foot_of_geom, reads_of
from .state import Readings, StepStateBuilder
from .targets import robot_targets

#: Why the action difference is not audited for a torque-commanding controller.
NO_SETPOINTS = "the controller commands torques, not PD setpoints (Table I's actions)"


class _Recording:
    """The trial's controller, keeping the command and targets of its last call."""

    def __init__(self, controller):
        self._c = controller
        self.command = np.zeros(3)
        self.targets: Optional[np.ndarray] = None

    def act(self, obs, command):
        self.command = np.array([command.vx_m_s, command.vy_m_s, command.yaw_rate_rad_s])
        self.targets = np.asarray(self._c.act(obs, command), dtype=float).copy()
        return self.targets

    def __getattr__(self, name):
        return getattr(self._c, name)


class _Sampler:
    """The observer of the replay: a reward state's readings every ``dt`` of simulated time."""

    def __init__(self, robot, controller: _Recording, spec: RewardSpec, dt: float):
        self.robot, self.controller, self.dt = robot, controller, dt
        self.targets = robot_targets(robot)
        self.reads = reads_of(spec)
        self.feet = foot_of_geom(robot)
        self.samples: list[dict] = []
        self._k = -1

    def __call__(self, robot) -> None:
        t = float(robot.data.time)
        k = int(np.floor(t / self.dt + 1e-6))     # the 20 ms grid point this call reaches
        if self.controller.targets is None or (self.samples and k <= self._k):
            return
        self._k = k
        d, base, feet = robot.data, robot.base_id, self.targets.foot_bodies
        force = robot.external_force_n
        sample = {"time": t, "command": self.controller.command.copy(), "action": self.controller.targets.copy(),
                  "push": np.zeros(3) if force is None else np.array(force, dtype=float),
                  "base_quat": d.xquat[base].copy(), "base_pos": d.xpos[base].copy(), "base_vel": robot.base_velocity(),
                  "feet_pos": d.xpos[feet].copy(), "feet_quat": d.xquat[feet].copy(), "contact": robot.foot_contacts(),
                  "arm_qpos": d.qpos[self.targets.arm_qpos_idx].copy(), "torque": robot.drive.torque_nm.copy(),
                  "feet_force": feet_forces(robot, self.feet) if "feet_force" in self.reads else np.zeros(2)}
        self.samples.append(sample)


def _states(sampler: _Sampler, order: np.ndarray):
    """The reward states of the samples, one after another (the training env's builder, a batch of one)."""
    s = sampler.samples
    na = len(s[0]["action"])
    builder = StepStateBuilder(1, na, sampler.dt)
    readings = Readings(1, len(sampler.targets.arm_qpos_idx), len(s[0]["torque"]))
    rows = np.array([0])
    states = []
    for k, x in enumerate(s):
        readings.base_quat[0], readings.base_pos[0], readings.base_vel[0] = x["base_quat"], x["base_pos"], x["base_vel"]
        readings.feet_pos[0], readings.feet_quat[0], readings.contact[0] = x["feet_pos"], x["feet_quat"], x["contact"]
        readings.arm_qpos[0], readings.torque[0], readings.feet_force[0] = x["arm_qpos"], x["torque"], x["feet_force"]
        if k == 0:
            builder.reset(rows, readings)
        states.append(builder.build(rows, x["command"][None, :], x["action"][None, order], readings))
    return RewardState(**{f.name: np.concatenate([getattr(x, f.name) for x in states]) for f in fields(RewardState)})


def _pushes(samples: list[dict]) -> np.ndarray:
    on = np.array([np.any(x["push"] != 0) for x in samples])
    t = np.array([x["time"] for x in samples])
    starts = np.flatnonzero(on & ~np.concatenate([[False], on[:-1]]))
    ends = np.flatnonzero(on & ~np.concatenate([on[1:], [False]]))
    return np.column_stack([t[starts], t[np.minimum(ends + 1, t.size - 1)]]) if starts.size else np.zeros((0, 2))


def replay_audit(campaign_dir: str | Path, trial_id: str, spec: Optional[RewardSpec] = None,
                 dt_s: float = CONTROL_DT_S) -> dict:
    """The physics audit of one simulated trial of a campaign (module docstring)."""
    from ..campaign import load_campaign
    from ..protocols import protocol_from_data
    from ..store import Store
    from ..sim.procedures import PROCEDURES, TrialError
    from ..sim.registry import resolve_controller
    from ..sim.robot import SimRobot
    from ..sim.targets import task_for
    from ..sim.trace import TraceRecorder, load_trial_trace
    from ..sim.variation import Variation

    spec = spec or paper_reward_spec()
    campaign = load_campaign(campaign_dir)
    trial = campaign.trial(trial_id)
    stored = load_trial_trace(campaign_dir, trial_id)
    with Store.open(campaign.path) as store:
        record = store.latest(trial_id)
    sim = (record.model_dump(mode="json").get("sim") if record is not None else None) or {}
    if not sim:
        raise ValidationError(f"{trial_id}: no simulated record to run again")
    robot_spec = str(stored.meta.get("robot") or sim["robot"]["name"])
    task = task_for(campaign, trial, robot_spec, sim["controller"]["spec"], int(sim["campaign_seed"]), traces=False)
    protocol = protocol_from_data(task.protocol, f"protocol {trial.protocol}")
    robot = SimRobot.from_profile(task.robot)
    controller = _Recording(resolve_controller(task.controller, robot))
    variation = Variation.draw(protocol.sim, task.seed)
    robot.set_variation(variation)
    applied = variation.as_dict()
    if trial.test == TestName.PUSH:
        from ..sim.seeding import push_onset_jitter_s
        applied["push_onset_jitter_s"] = push_onset_jitter_s(task.seed, protocol.sim.push_onset_jitter_s)
    sampler = _Sampler(robot, controller, spec, dt_s)
    kwargs = {"work_definition": task.work_definition} if trial.test == TestName.VELOCITY else {}
    trace = TraceRecorder(robot)
    try:
        PROCEDURES[trial.test](robot, controller, protocol, trial, task.seed, variation=applied, observer=sampler,
                               trace=trace, **kwargs)
    except TrialError:
        pass     # an aborted trial is audited up to where it ended
    if len(sampler.samples) < 2:
        raise SawbenchError(f"{trial_id}: the replay gave fewer than two control steps to audit")
    order = np.arange(len(sampler.samples[0]["action"]))
    state = _states(sampler, order)
    time_s = np.array([x["time"] for x in sampler.samples])
    missing = {"action_difference": NO_SETPOINTS} if isinstance(robot.drive, TorqueDrive) else {}
    window = getattr(protocol, "recovery_window_s", None)
    doc = audit_states(state, time_s, dt_s, _pushes(sampler.samples), spec, sampler.targets.targets, missing,
                       None if window is None else float(window))
    end = stored.columns["base.x_m"][np.isfinite(stored.columns["base.x_m"])][-1], \
        stored.columns["base.y_m"][np.isfinite(stored.columns["base.y_m"])][-1]
    gap = float(np.hypot(end[0] - robot.data.xpos[robot.base_id, 0], end[1] - robot.data.xpos[robot.base_id, 1]))
    return {"trial_id": trial_id, "test": trial.test, "controller": trial.controller, "robot": robot.profile.name,
            "fell": stored.meta.get("fell"), "source": "physics", "base_height_target_from": "the robot's targets",
            "replay_matches_trace": gap < 1e-3, "replay_end_gap_m": gap, **doc}
