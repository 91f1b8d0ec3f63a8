"""The default biped's standing-and-walking controller (model based, no learning).

Each tick (500 Hz) it reads the full state, advances the command ramps and the
commanded heading, runs the gait state machine (:mod:`.gait`), places the swing foot
from the DCM (:mod:`.dcm`) and turns the resulting motion tasks into joint torques
with whole-body inverse dynamics (:mod:`.wbc`). See ``docs/default-biped.md``.
"""
from __future__ import annotations

import copy

import mujoco
import numpy as np

from sawbench.sim.controller import Command, Observation
from . import dcm
from .geometry import STAND_PELVIS_M, BipedGeometry
from .gait import (RECOVERY_SHIFT_S, RECOVERY_STEP_S, REPLAN_UNTIL, SHIFT, STAND, STEP_S, SWING,
                   WALK_SHIFT_S, GaitState, SwingTrajectory, other, touchdown)
from .support import convex_hull, inside_margin, surely_inside
from .wbc import FOOT_SIDES, Task, WholeBodyController, heading_error

#: Command ramps (per second).
LINEAR_RAMP_M_S2 = 0.5
YAW_RAMP_RAD_S2 = 2.0
#: Pelvis heights (m): standing is the ``stand`` keyframe's (:mod:`.geometry`, 0.96 m for the
#: shipped model), walking this much lower, to keep the stance knee bent.
WALK_DROP_M = 0.10
WALK_PELVIS_M = STAND_PELVIS_M - WALK_DROP_M
PELVIS_RATE_M_S = 0.25
#: The pendulum height behind omega (the nominal step width is the hips' spacing, :mod:`.geometry`).
PENDULUM_HEIGHT_M = 0.90
#: Step limits, heading frame, relative to the stance foot (m).
WALK_X_M = (-0.35, 0.50)
RECOVERY_X_M = (-0.45, 0.55)
LATERAL_M = (0.14, 0.45)
MAX_STEP_YAW_RAD = 0.35
#: Push detection: DCM outside the support polygon shrunk by this margin (m).
CAPTURE_MARGIN_M = 0.03
#: Per-step speed integrator: gain, range of the relative forward correction, lateral limit (m/s).
SPEED_GAIN = 0.25
SPEED_SCALE_RANGE = (-0.3, 0.5)
LATERAL_CORRECTION_M_S = 0.15
#: Stop stepping at a touchdown when the DCM is this close to the feet midpoint (m)
#: and the centre of mass slower than this (m/s).
STOP_DCM_M = 0.08
STOP_SPEED_M_S = 0.3

#: How far the single-support centre of pressure may move from the sole centre (m, x / y).
COP_LIMIT_M = np.array([0.07, 0.03])

# task gains: (kp [1/s^2], kd [1/s], weight)
COM_STAND = (40.0, 13.0, 3.0)
COM_PENDULUM_WEIGHT = 3.0
PELVIS_HEIGHT = (200.0, 28.0, 10.0)
TORSO_TILT = (150.0, 25.0, 2.0)
TORSO_YAW_DOUBLE = (150.0, 25.0)
TORSO_YAW_SINGLE = (40.0, 12.0)
POSTURE = (30.0, 8.0, 0.1)
SWING_LINEAR = (500.0, 45.0, 3.0)
SWING_ANGULAR = (300.0, 35.0)
KNEE_FLOOR_RAD = 0.25
KNEE_FLOOR = (200.0, 25.0, 3.0)


def _ramp(current: float, target: float, rate: float, dt: float) -> float:
    step = rate * dt
    return current + dcm.clamp(target - current, -step, step)


def _wrap(a: float) -> float:
    return float(np.arctan2(np.sin(a), np.cos(a)))


class DefaultBipedController:
    """Standing, walking, turning and push recovery for the sawbench default biped.

    Implements :class:`sawbench.sim.controller.Controller` with torque targets.
    The keyword arguments select a configuration (named ones are in :mod:`.variants`):
    ``step_s`` single-support time of a walking step, ``recovery_step_s`` that of the first
    push-recovery step, ``recovery_stepping`` whether a push that moves the DCM out of the
    feet is answered with a step (otherwise ankles and hips alone), ``walk_pelvis_m`` the
    pelvis height while stepping (default: :data:`WALK_DROP_M` below the standing height).
    The robot's dimensions are read from the model at every reset (:mod:`.geometry`).
    """

    rate_hz = 500.0

    def __init__(self, *, step_s: float = STEP_S, recovery_step_s: float = RECOVERY_STEP_S,
                 recovery_stepping: bool = True, walk_pelvis_m: float | None = None) -> None:
        self.step_s = float(step_s)
        self.recovery_step_s = float(recovery_step_s)
        self.recovery_stepping = bool(recovery_stepping)
        self._walk_pelvis_m = None if walk_pelvis_m is None else float(walk_pelvis_m)
        self.geometry = BipedGeometry()
        self.wbc: WholeBodyController | None = None

    @property
    def walk_pelvis_m(self) -> float:
        """Pelvis height while stepping (m)."""
        if self._walk_pelvis_m is not None:
            return self._walk_pelvis_m
        return self.geometry.stand_pelvis_m - WALK_DROP_M

    # ------------------------------------------------------------------ setup
    def reset(self, model: mujoco.MjModel, seed: int) -> None:
        """Start an episode on ``model``; the controller is deterministic, ``seed`` is unused.

        The controller works on its own copy of ``model`` with the derived constants
        recomputed (``mj_setConst``): a model whose link masses were scaled in place
        still carries the compile-time subtree masses, and MuJoCo's centre of mass and its
        Jacobian would then be off by the scale (15 cm at 5 m for a 3 % change).
        """
        model = copy.deepcopy(model)
        mujoco.mj_setConst(model, mujoco.MjData(model))
        self.geometry = BipedGeometry.from_model(model)
        self.wbc = WholeBodyController(model, self.geometry.sole_half_m)
        hx, hy = self.geometry.sole_half_m
        self._sole_corners = [np.array([sx, sy]) for sx in (hx, -hx) for sy in (hy, -hy)]  # sole frame
        self.nv = model.nv
        joint_ids = model.actuator_trnid[:, 0]
        self._act_qpos = model.jnt_qposadr[joint_ids].astype(int)
        self._act_dof = model.jnt_dofadr[joint_ids].astype(int)
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stand")
        key_qpos = model.key_qpos[key] if key >= 0 else model.qpos0
        self._posture_q = key_qpos[self._act_qpos].copy()
        self._posture_jac = np.zeros((len(self._act_dof), self.nv))
        self._posture_jac[np.arange(len(self._act_dof)), self._act_dof] = 1.0
        self._knee = {}
        for side in FOOT_SIDES:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{side}_knee")
            row = np.zeros((1, self.nv))
            row[0, model.jnt_dofadr[jid]] = 1.0
            self._knee[side] = (int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid]), row)
        self._touch_adr = {}
        for side in FOOT_SIDES:
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{side}_foot_touch")
            self._touch_adr[side] = int(model.sensor_adr[sid]) if sid >= 0 else None
        self.weight_n = float(np.sum(model.body_mass)) * 9.81
        self.omega = dcm.natural_frequency(PENDULUM_HEIGHT_M)
        self._pelvis_z_jac = np.zeros((1, self.nv))
        self._pelvis_z_jac[0, 2] = 1.0
        self.gait = GaitState(step_s=self.step_s)
        self.cmd = np.zeros(3)  # ramped vx, vy, yaw rate
        self.heading: float | None = None
        self.pelvis_ref = self.geometry.stand_pelvis_m
        self.last_time: float | None = None
        self.stand_com_target: np.ndarray | None = None
        #: One entry per touchdown: (time s, landed foot, sole xy, step velocity in the heading frame).
        self.step_log: list[tuple[float, str, np.ndarray, np.ndarray]] = []

    # ------------------------------------------------------------------ helpers
    def _touch(self, obs: Observation, side: str) -> float:
        adr = self._touch_adr[side]
        if adr is None or adr >= len(obs.sensordata):
            return 0.0
        return float(obs.sensordata[adr])

    def _support_hull(self) -> list[tuple[float, float]]:
        st = self.wbc.state
        pts = []
        for side in FOOT_SIDES:
            r = st.sole_rot[side][:2, :2]
            c = st.sole_pos[side][:2]
            for corner in self._sole_corners:
                pts.append(c + r @ corner)  # a matrix-vector product as before: the same rounding
        return convex_hull(pts)

    def _outer_corners(self) -> list[tuple[float, float]]:
        """The outer corners of the soles (right back, right front, left front, left back): with
        the feet side by side a counter-clockwise quadrilateral inside the support polygon.
        In Python floats; :func:`.support.surely_inside` allows for their rounding."""
        st = self.wbc.state
        hx, hy = self.geometry.sole_half_m
        out = []
        for side, corners in (("right", ((-hx, -hy), (hx, -hy))), ("left", ((hx, hy), (-hx, hy)))):
            (r00, r01, _), (r10, r11, _), _ = st.sole_rot[side].tolist()
            px, py, _ = st.sole_pos[side].tolist()
            out += [(px + r00 * lx + r01 * ly, py + r10 * lx + r11 * ly) for lx, ly in corners]
        return out

    def _start_swing(self, side: str, now: float, step_s: float) -> None:
        st = self.wbc.state
        g = self.gait
        g.phase, g.phase_start_s, g.swing_side, g.step_s = SWING, now, side, step_s
        pos = st.sole_pos[side]
        g.swing = SwingTrajectory(start_xy=pos[:2].copy(), start_z=float(pos[2]), start_yaw=st.sole_yaw(side),
                                  duration_s=step_s, target_xy=pos[:2].copy(), target_yaw=st.sole_yaw(side))
        g.step_start_com = st.com[:2].copy()
        g.step_start_s = now
        g.dcm_end_target = None

    def _plan_landing(self, t_in: float) -> None:
        """Re-plan the swing foot's landing point from the predicted DCM."""
        st, g = self.wbc.state, self.gait
        stance = g.stance_side
        p_st = st.sole_pos[stance][:2]
        t_left = g.step_s - t_in
        xi = dcm.dcm(st.com[:2], st.com_vel[:2], self.omega)
        xi_t = dcm.predict_dcm(xi, p_st, self.omega, t_left)
        yaw_t = self.heading + self.cmd[2] * max(t_left, 0.0)
        vel = np.array([self.cmd[0] * (1.0 + g.speed_correction[0]), self.cmd[1] + g.speed_correction[1]])
        d1, d2 = dcm.step_vectors(g.swing_side, vel, self.step_s, self.geometry.step_width_m)
        rot = dcm.rot2(yaw_t)
        beta = rot @ dcm.periodic_offset(d1, d2, self.omega, self.step_s)
        step_h = rot.T @ (xi_t - beta - p_st)
        limits_x = RECOVERY_X_M if g.recovering else WALK_X_M
        step_h = dcm.clamp_step(step_h, g.swing_side, limits_x, LATERAL_M)
        g.swing.target_xy = p_st + rot @ step_h
        # the DCM wanted at touchdown for that (possibly clamped) landing point
        g.dcm_end_target = g.swing.target_xy + beta
        stance_yaw = st.sole_yaw(stance)
        dyaw = dcm.clamp(_wrap(yaw_t - stance_yaw), -MAX_STEP_YAW_RAD, MAX_STEP_YAW_RAD)
        g.swing.target_yaw = stance_yaw + dyaw

    def _on_touchdown(self, now: float, command_is_stand: bool) -> None:
        st, g = self.wbc.state, self.gait
        dur = max(now - g.step_start_s, 1e-3)
        rot = dcm.rot2(self.heading)
        v_meas = rot.T @ ((st.com[:2] - g.step_start_com) / dur)
        g.last_step_vel = (g.last_step_vel + [v_meas])[-2:]
        self.step_log.append((now, g.swing_side, st.sole_pos[g.swing_side][:2].copy(), v_meas,
                              g.swing.target_xy.copy(), now - g.phase_start_s))
        g.step_count += 1
        ramp_done = bool(np.all(np.abs(self.cmd - self._command_target) < 1e-6))
        if not g.recovering and ramp_done and g.step_count >= 3 and len(g.last_step_vel) == 2:
            # two-step means cancel the left/right sway
            v2 = 0.5 * (g.last_step_vel[0] + g.last_step_vel[1])
            corr = g.speed_correction
            if abs(self.cmd[0]) > 0.1:
                # relative in x, so it shrinks with the command when the robot is told to stop
                corr[0] = np.clip(corr[0] + SPEED_GAIN * (self.cmd[0] - v2[0]) / self.cmd[0], *SPEED_SCALE_RANGE)
            corr[1] = np.clip(corr[1] + SPEED_GAIN * (self.cmd[1] - v2[1]), -LATERAL_CORRECTION_M_S, LATERAL_CORRECTION_M_S)
        landed = g.swing_side
        mid = 0.5 * (st.sole_pos["left"][:2] + st.sole_pos["right"][:2])
        xi = dcm.dcm(st.com[:2], st.com_vel[:2], self.omega)
        if (command_is_stand and np.linalg.norm(xi - mid) < STOP_DCM_M
                and np.linalg.norm(st.com_vel[:2]) < STOP_SPEED_M_S):
            g.phase, g.phase_start_s = STAND, now
            g.recovering = False
            g.speed_correction = np.zeros(2)
            g.last_step_vel = []
            self.stand_com_target = None
            return
        if g.recovering and g.step_count >= 1:
            g.recovering = False  # later steps follow the normal walking limits
        self._start_swing(other(landed), now, self.step_s)

    # ------------------------------------------------------------------ main
    def act(self, obs: Observation, command: Command) -> np.ndarray:
        """Joint torques (N m, profile actuator order) for the current state and command."""
        st = self.wbc.update(obs.qpos, obs.qvel)
        now = obs.time_s
        dt = 1.0 / self.rate_hz if self.last_time is None else max(now - self.last_time, 0.0)
        self.last_time = now
        if self.heading is None:
            self.heading = st.pelvis_yaw()
            self.gait.phase_start_s = now
        self.cmd[0] = _ramp(self.cmd[0], command.vx_m_s, LINEAR_RAMP_M_S2, dt)
        self.cmd[1] = _ramp(self.cmd[1], command.vy_m_s, LINEAR_RAMP_M_S2, dt)
        self.cmd[2] = _ramp(self.cmd[2], command.yaw_rate_rad_s, YAW_RAMP_RAD_S2, dt)
        self.heading += self.cmd[2] * dt
        self._command_target = np.array([command.vx_m_s, command.vy_m_s, command.yaw_rate_rad_s])
        ramped_stand = all(abs(v) < 1e-9 for v in self.cmd.tolist()) and command.is_stand
        g = self.gait

        mid = 0.5 * (st.sole_pos["left"][:2] + st.sole_pos["right"][:2])
        if g.phase == STAND:
            xi = dcm.dcm(st.com[:2], st.com_vel[:2], self.omega)
            if (self.recovery_stepping and not surely_inside(tuple(xi.tolist()), self._outer_corners(), CAPTURE_MARGIN_M)
                    and inside_margin(xi, self._support_hull()) < CAPTURE_MARGIN_M):
                rot = dcm.rot2(self.heading)
                err = rot.T @ (xi - mid)
                g.swing_side = "left" if err[1] > 0 else "right"
                g.phase, g.phase_start_s, g.shift_s, g.recovering = SHIFT, now, RECOVERY_SHIFT_S, True
                g.step_count = 0
            elif not command.is_stand:
                if command.yaw_rate_rad_s != 0.0 and command.vy_m_s == 0.0:
                    g.swing_side = "left" if command.yaw_rate_rad_s > 0 else "right"
                elif command.vy_m_s != 0.0:
                    g.swing_side = "left" if command.vy_m_s > 0 else "right"
                else:
                    g.swing_side = "left"
                g.phase, g.phase_start_s, g.shift_s, g.recovering = SHIFT, now, WALK_SHIFT_S, False
                g.step_count = 0
        if g.phase == SHIFT and now - g.phase_start_s >= g.shift_s:
            self._start_swing(g.swing_side, now, self.recovery_step_s if g.recovering else self.step_s)

        if g.phase == SWING:
            t_in = now - g.phase_start_s
            side = g.swing_side
            if touchdown(t_in, g.step_s, float(st.sole_pos[side][2]), self._touch(obs, side), self.weight_n):
                self._on_touchdown(now, ramped_stand)
            elif t_in <= REPLAN_UNTIL * g.step_s:
                self._plan_landing(t_in)

        # ---------------------------------------------------------------- tasks
        walking = g.phase != STAND
        self.pelvis_ref = _ramp(self.pelvis_ref, self.walk_pelvis_m if walking else self.geometry.stand_pelvis_m,
                                PELVIS_RATE_M_S, dt)
        tasks: list[Task] = []
        if g.phase == SWING:
            stance = (g.stance_side,)
            acc = self.omega ** 2 * (st.com[:2] - self._stance_cop(now - g.phase_start_s))
            tasks.append(Task(st.jac_com[:2], acc, COM_PENDULUM_WEIGHT))
            tasks.extend(self._swing_tasks(now - g.phase_start_s))
            yaw_gains = TORSO_YAW_SINGLE
            qk, dk, row = self._knee[g.stance_side]
            if obs.qpos[qk] < KNEE_FLOOR_RAD:
                kp, kd, w = KNEE_FLOOR
                tasks.append(Task(row, np.array([kp * (KNEE_FLOOR_RAD - obs.qpos[qk]) - kd * obs.qvel[dk]]), w))
        else:
            stance = FOOT_SIDES
            target = mid
            kp, kd, w = COM_STAND
            if g.phase == SHIFT:
                tasks.append(Task(st.jac_com[:2], self._shift_com_acc(), w))
            else:
                tasks.append(Task(st.jac_com[:2], kp * (target - st.com[:2]) - kd * st.com_vel[:2], w))
            yaw_gains = TORSO_YAW_DOUBLE
        kp, kd, w = PELVIS_HEIGHT
        tasks.append(Task(self._pelvis_z_jac, np.array([kp * (self.pelvis_ref - st.pelvis_pos[2]) - kd * st.pelvis_vel[2]]), w))
        err = heading_error(st.pelvis_rot, self.heading)
        kp_t, kd_t, w = TORSO_TILT
        acc = np.empty(3)
        acc[:2] = kp_t * err[:2] - kd_t * st.pelvis_angvel[:2]
        acc[2] = yaw_gains[0] * err[2] + yaw_gains[1] * (self.cmd[2] - st.pelvis_angvel[2])
        tasks.append(Task(st.jac_pelvis_rot, acc, w))
        kp, kd, w = POSTURE
        q = obs.qpos[self._act_qpos]
        qd = obs.qvel[self._act_dof]
        tasks.append(Task(self._posture_jac, kp * (self._posture_q - q) - kd * qd, w))
        return self.wbc.solve(stance, tasks)

    def _stance_cop(self, t_in: float) -> np.ndarray:
        """Centre of pressure for single support: the foot centre, moved (within the sole)
        so the DCM reaches its touchdown target even when the step was clamped."""
        st, g = self.wbc.state, self.gait
        p = st.sole_pos[g.stance_side][:2]
        if g.dcm_end_target is None:
            return p
        xi = dcm.dcm(st.com[:2], st.com_vel[:2], self.omega)
        e = np.exp(self.omega * max(g.step_s - t_in, 0.05))
        cop = (g.dcm_end_target - xi * e) / (1.0 - e)
        r = st.sole_rot[g.stance_side][:2, :2]
        local = r.T @ (cop - p)
        local = np.minimum(np.maximum(local, -COP_LIMIT_M), COP_LIMIT_M)  # np.clip's values, without its cost
        return p + r @ local

    def _shift_com_acc(self) -> np.ndarray:
        """CoM acceleration that drives the DCM to where the coming single support should start.

        That point is the stance foot plus the periodic DCM offset of the gait being
        started, so the first step already looks like a steady one. The centre of
        pressure that realises ``xi_dot = -(xi - xi_ref) / tau`` is
        ``cop = xi + (xi - xi_ref) / (omega tau)``.
        """
        st, g = self.wbc.state, self.gait
        stance = g.stance_side
        p_st = st.sole_pos[stance][:2]
        rot = dcm.rot2(self.heading)
        if g.recovering:
            xi_ref = p_st
        else:
            # the stance foot's own periodic offset: it was "placed" by the step d2 before the swing step d1
            d1, d2 = dcm.step_vectors(g.swing_side, self.cmd[:2], self.step_s, self.geometry.step_width_m)
            xi_ref = p_st + rot @ dcm.periodic_offset(d2, d1, self.omega, self.step_s)
        xi = dcm.dcm(st.com[:2], st.com_vel[:2], self.omega)
        remaining = max(g.shift_s - (self.last_time - g.phase_start_s), 0.05)
        cop = xi + (xi - xi_ref) / (self.omega * remaining)
        return self.omega ** 2 * (st.com[:2] - cop)

    def _swing_tasks(self, t_in: float) -> list[Task]:
        st, g = self.wbc.state, self.gait
        side = g.swing_side
        pos, vel, acc_ff, yaw, yaw_rate = g.swing.reference(t_in)
        kp, kd, w = SWING_LINEAR
        v6 = st.sole_vel6[side]
        bias = st.sole_bias_acc[side]
        acc = acc_ff + kp * (pos - st.sole_pos[side]) + kd * (vel - v6[:3]) - bias[:3]
        kpa, kda = SWING_ANGULAR
        err = heading_error(st.sole_rot[side], yaw)
        w_des = np.array([0.0, 0.0, yaw_rate])
        acc_r = kpa * err + kda * (w_des - v6[3:]) - bias[3:]
        return [Task(st.jac_sole[side], np.concatenate([acc, acc_r]), w)]
