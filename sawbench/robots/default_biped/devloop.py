"""A small, direct MuJoCo loop for developing and testing the default biped's controller.

The real runner is ``sawbench simulate`` (robot profile, drive law, protocols, records).
This loop only steps MuJoCo at the model's 1 kHz, calls the controller at its own rate,
writes torques to ``data.ctrl`` (clipped to the control range), optionally pulls at the
rope site with a horizontal force for a while, and returns trajectory statistics.

Example::

    from sawbench.robots.default_biped import MODEL_PATH, make_controller
    from sawbench.robots.default_biped.devloop import run, Push
    from sawbench.sim.controller import Command
    stats = run(make_controller(), MODEL_PATH, [(1.0, Command(vx_m_s=1.0)), (11.0, Command())], seconds=14)
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from sawbench.sim.controller import STAND, Command, Observation

#: Fall criteria used by this loop (the profile states the ones ``simulate`` uses).
FALL_PELVIS_HEIGHT_M = 0.55
FALL_TILT_DEG = 50.0


@dataclass(frozen=True)
class Push:
    """A horizontal pull at the rope site: world-frame force (N), onset and duration (s)."""

    force_n: tuple[float, float]
    onset_s: float
    duration_s: float


def _command_at(schedule: Sequence[tuple[float, Command]], t: float) -> Command:
    cmd = STAND
    for start, c in schedule:
        if t >= start:
            cmd = c
    return cmd


def _non_foot_floor_contact(model: mujoco.MjModel, data: mujoco.MjData, floor: int, feet: set[int]) -> bool:
    for i in range(data.ncon):
        c = data.contact[i]
        g1, g2 = c.geom1, c.geom2
        if g1 == floor and g2 not in feet or g2 == floor and g1 not in feet:
            return True
    return False


def run(controller, model_path: str | Path, command_schedule: Sequence[tuple[float, Command]] = (),
        push: Push | None = None, seconds: float = 5.0, seed: int = 0, init_qpos_noise: float = 0.0,
        stop_on_fall: bool = True) -> dict:
    """Simulate ``seconds`` of the controller on the model; returns trajectory statistics.

    ``command_schedule`` is a list of (start time s, Command); before the first entry the
    command is stand. ``init_qpos_noise`` adds seeded uniform noise (rad) to the joint
    angles of the ``stand`` keyframe. Returned keys: ``time_s``, ``base_xy``, ``yaw``
    (unwrapped), ``com`` (at the controller rate), ``fell``, ``fall_time_s``,
    ``fall_reason``, ``foot_corners_xy`` (8 sole corners at the end), ``wall_s``, ``wall_per_sim_s``, ``max_abs_torque``,
    ``positive_work_j`` (Σ over motors of ∫ max(τ·q̇, 0) dt, the paper's positive motor work),
    ``touch_n`` (left and right sole touch sensors, N, at the controller rate).
    """
    model = mujoco.MjModel.from_xml_path(str(model_path))
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stand")
    mujoco.mj_resetDataKeyframe(model, data, key)
    rng = np.random.default_rng(seed)
    if init_qpos_noise > 0:
        data.qpos[7:] += rng.uniform(-init_qpos_noise, init_qpos_noise, model.nq - 7)
    mujoco.mj_forward(model, data)
    controller.reset(model, seed)
    decimation = int(round(1.0 / (controller.rate_hz * model.opt.timestep)))
    pelvis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    rope = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "rope")
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    feet = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("left_foot", "right_foot")}
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    n_steps = int(round(seconds / model.opt.timestep))
    times, base_xy, yaw, com = [], [], [], []
    fell, fall_time, reason = False, None, None
    max_tau = np.zeros(model.nu)
    act_dof = model.jnt_dofadr[model.actuator_trnid[:, 0]]
    touch_adr = [int(model.sensor_adr[model.sensor(f"{side}_foot_touch").id]) for side in ("left", "right")]
    touch = []
    positive_work = 0.0
    t0 = time.perf_counter()
    for k in range(n_steps):
        t = data.time
        if k % decimation == 0:
            obs = Observation(time_s=t, qpos=data.qpos.copy(), qvel=data.qvel.copy(), sensordata=data.sensordata.copy())
            tau = np.asarray(controller.act(obs, _command_at(command_schedule, t)), dtype=float)
            data.ctrl[:] = np.clip(tau, lo, hi)
            np.maximum(max_tau, np.abs(data.ctrl), out=max_tau)
            times.append(t)
            base_xy.append(data.qpos[:2].copy())
            r = data.xmat[pelvis].reshape(3, 3)
            yaw.append(np.arctan2(r[1, 0], r[0, 0]))
            com.append(data.subtree_com[pelvis].copy())
            touch.append(data.sensordata[touch_adr].copy())
            tilt = np.degrees(np.arccos(np.clip(r[2, 2], -1, 1)))
            if not fell:
                if data.qpos[2] < FALL_PELVIS_HEIGHT_M:
                    reason = "pelvis height"
                elif tilt > FALL_TILT_DEG:
                    reason = "tilt"
                elif _non_foot_floor_contact(model, data, floor, feet):
                    reason = "non-foot contact"
                if reason:
                    fell, fall_time = True, t
                    if stop_on_fall:
                        break
        data.xfrc_applied[pelvis] = 0.0
        if push is not None and push.onset_s <= t < push.onset_s + push.duration_s:
            f = np.array([push.force_n[0], push.force_n[1], 0.0])
            arm = data.site_xpos[rope] - data.xipos[pelvis]
            data.xfrc_applied[pelvis, :3] = f
            data.xfrc_applied[pelvis, 3:] = np.cross(arm, f)
        mujoco.mj_step(model, data)
        # motor power after the step (the torque acting on the joint velocity it produced)
        power = data.actuator_force * data.qvel[act_dof]
        positive_work += float(np.sum(np.maximum(power, 0.0))) * model.opt.timestep
        if not np.all(np.isfinite(data.qpos)):
            fell, fall_time, reason = True, data.time, "numerical"
            break
    wall = time.perf_counter() - t0
    corners = []
    for side in ("left", "right"):
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{side}_sole")
        rot = data.site_xmat[sid].reshape(3, 3)
        for sx in (0.11, -0.11):
            for sy in (0.05, -0.05):
                corners.append((data.site_xpos[sid] + rot @ np.array([sx, sy, 0.0]))[:2])
    sim_s = max(data.time, 1e-9)
    return {
        "time_s": np.array(times), "base_xy": np.array(base_xy), "yaw": np.unwrap(np.array(yaw)),
        "com": np.array(com), "fell": fell, "fall_time_s": fall_time, "fall_reason": reason,
        "foot_corners_xy": np.array(corners), "wall_s": wall, "wall_per_sim_s": wall / sim_s, "max_abs_torque": max_tau,
        "positive_work_j": positive_work, "touch_n": np.array(touch),
    }
