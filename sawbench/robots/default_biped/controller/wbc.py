"""Whole-body inverse dynamics as a weighted least-squares problem with contact forces >= 0.

Unknowns are the generalized accelerations ``qdd`` and, for every stance foot, 16
non-negative coefficients: one per edge of a friction pyramid at each of the four sole
corners. A stance foot's contact force is their combination, so its centre of pressure
stays inside the sole and the friction cone is respected by construction.

Every row ``a . x = b`` enters the objective as ``w * (a . x - b)^2``. The floating-base
equations of motion and the zero acceleration of the stance feet get a large weight
(they are effectively hard: a softer weight lets the solver trade contact away and the
feet tip); the tasks (centre of mass, pelvis, swing foot, posture) follow.

The accelerations are eliminated with a QR factorisation; the remaining problem in the
contact coefficients is a non-negative least squares solved by ``scipy.optimize.nnls``.
Joint torques follow from the joint rows of ``M qdd + h - Jc^T f``.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import nnls

FOOT_SIDES = ("left", "right")

#: Friction coefficient assumed by the controller (below the model's 1.0 on purpose).
MU = 0.6
#: How far inside the sole's edges the contact corners are (m), so that the centre of pressure
#: keeps a margin; the shipped sole's corners are then 0.105 x 0.045 from its centre.
SOLE_MARGIN_M = 0.005
SOLE_HALF_X_M = 0.105
SOLE_HALF_Y_M = 0.045

W_DYNAMICS = 1e4
W_CONTACT = 1e4
W_REG_QDD = 1e-4
W_REG_FORCE = 1e-7


@dataclass
class Task:
    """Rows ``J qdd = acc`` of a motion task with weight ``weight``."""

    jacobian: np.ndarray
    acc: np.ndarray
    weight: float


class RobotState:
    """Kinematic and dynamic quantities of one control tick (world frame).

    Filled by :meth:`WholeBodyController.update`; arrays are reused between ticks.
    """

    def __init__(self, nv: int):
        self.nv = nv
        self.com = np.zeros(3)
        self.com_vel = np.zeros(3)
        self.jac_com = np.zeros((3, nv))
        self.pelvis_pos = np.zeros(3)
        self.pelvis_vel = np.zeros(3)
        self.pelvis_rot = np.eye(3)
        self.pelvis_angvel = np.zeros(3)
        self.jac_pelvis_rot = np.zeros((3, nv))
        self.sole_pos = {s: np.zeros(3) for s in FOOT_SIDES}
        self.sole_rot = {s: np.eye(3) for s in FOOT_SIDES}
        self.sole_vel6 = {s: np.zeros(6) for s in FOOT_SIDES}
        self.jac_sole = {s: np.zeros((6, nv)) for s in FOOT_SIDES}
        self.sole_bias_acc = {s: np.zeros(6) for s in FOOT_SIDES}
        self.qpos = np.zeros(nv + 1)
        self.qvel = np.zeros(nv)

    def sole_yaw(self, side: str) -> float:
        """Heading of a foot (rad): direction of its sole's x axis in the ground plane."""
        r = self.sole_rot[side]
        return float(np.arctan2(r[1, 0], r[0, 0]))

    def pelvis_yaw(self) -> float:
        """Heading of the pelvis (rad)."""
        r = self.pelvis_rot
        return float(np.arctan2(r[1, 0], r[0, 0]))


def _full_mass_matrix(m: mujoco.MjModel, d: mujoco.MjData, out: np.ndarray) -> None:
    """Dense inertia matrix; MuJoCo changed ``mj_fullM``'s arguments between versions."""
    if hasattr(d, "qM"):
        mujoco.mj_fullM(m, out, d.qM)
    else:
        mujoco.mj_fullM(m, d, out)


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (or of two 3-vectors).

    Written out because ``np.cross`` costs more than the arithmetic for such small
    arrays, and it is called several times per control tick.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a0.shape, b0.shape) + (3,))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def orientation_error(rot: np.ndarray, rot_des: np.ndarray) -> np.ndarray:
    """World-frame rotation vector (small-angle form) that turns ``rot`` towards ``rot_des``."""
    # the sum of the cross products of matching columns
    return 0.5 * cross_rows(rot.T, rot_des.T).sum(axis=0)


def yaw_rotation(yaw: float) -> np.ndarray:
    """Rotation matrix about world z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class WholeBodyController:
    """Computes joint torques that realise weighted motion tasks under contact constraints.

    Owns a private ``MjData`` for the dynamics, so the simulated robot's data is never
    touched.
    """

    def __init__(self, model: mujoco.MjModel, sole_half_m: tuple[float, float] | None = None):
        self.model = model
        self.data = mujoco.MjData(model)
        nv = model.nv
        self.nv = nv
        self.nu = model.nu
        self.state = RobotState(nv)
        self._pelvis_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
        self._sole_ids = {s: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{s}_sole") for s in FOOT_SIDES}
        # Actuator i drives the dof at actuator_trnid -> jnt_dofadr; gear 1 motors.
        jnt = model.actuator_trnid[:, 0]
        self.act_dof = model.jnt_dofadr[jnt].astype(int)
        self.act_gear = model.actuator_gear[:, 0].copy()
        self.ctrl_lo = model.actuator_ctrlrange[:, 0].copy()
        self.ctrl_hi = model.actuator_ctrlrange[:, 1].copy()
        self.mass_matrix = np.zeros((nv, nv))
        self.bias = np.zeros(nv)
        self._jp = np.zeros((3, nv))
        self._jr = np.zeros((3, nv))
        self._jdp = np.zeros((3, nv))
        self._jdr = np.zeros((3, nv))
        # Friction-pyramid edges (world frame, floor normal +z), 4 per corner.
        edges = np.array([[MU, 0, 1], [-MU, 0, 1], [0, MU, 1], [0, -MU, 1]], dtype=float)
        self._edges16 = np.tile(edges, (4, 1)).T  # (3, 16)
        # the corners a margin inside the sole (rounded to the micrometre: 0.05 - 0.005 is 0.045)
        hx, hy = ((SOLE_HALF_X_M, SOLE_HALF_Y_M) if sole_half_m is None
                  else (round(sole_half_m[0] - SOLE_MARGIN_M, 6), round(sole_half_m[1] - SOLE_MARGIN_M, 6)))
        corners = np.array([[sx * hx, sy * hy, 0.0] for sx in (1, -1) for sy in (1, -1)])
        self._corners_local = np.repeat(corners, 4, axis=0)  # (16, 3), one row per edge
        self.last_contact_force = {s: np.zeros(3) for s in FOOT_SIDES}

    # ------------------------------------------------------------------ state
    def update(self, qpos: np.ndarray, qvel: np.ndarray) -> RobotState:
        """Compute dynamics and kinematics at (qpos, qvel); returns the shared state."""
        m, d, st = self.model, self.data, self.state
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        _full_mass_matrix(m, d, self.mass_matrix)
        # h = Coriolis/centrifugal/gravity minus passive (joint damping) forces
        np.subtract(d.qfrc_bias, d.qfrc_passive, out=self.bias)
        st.qpos[:] = qpos
        st.qvel[:] = qvel
        mujoco.mj_jacSubtreeCom(m, d, st.jac_com, self._pelvis_id)
        st.com[:] = d.subtree_com[self._pelvis_id]
        st.com_vel[:] = st.jac_com @ qvel
        st.pelvis_pos[:] = qpos[:3]
        st.pelvis_vel[:] = qvel[:3]
        st.pelvis_rot[:] = d.xmat[self._pelvis_id].reshape(3, 3)
        # Free joint: angular velocity dofs 3:6 are in the body frame.
        st.jac_pelvis_rot[:] = 0.0
        st.jac_pelvis_rot[:, 3:6] = st.pelvis_rot
        st.pelvis_angvel[:] = st.pelvis_rot @ qvel[3:6]
        for side in FOOT_SIDES:
            sid = self._sole_ids[side]
            mujoco.mj_jacSite(m, d, self._jp, self._jr, sid)
            mujoco.mj_jacDot(m, d, self._jdp, self._jdr, d.site_xpos[sid], m.site_bodyid[sid])
            js = st.jac_sole[side]
            js[:3] = self._jp
            js[3:] = self._jr
            st.sole_vel6[side][:] = js @ qvel
            st.sole_bias_acc[side][:3] = self._jdp @ qvel
            st.sole_bias_acc[side][3:] = self._jdr @ qvel
            st.sole_pos[side][:] = d.site_xpos[sid]
            st.sole_rot[side][:] = d.site_xmat[sid].reshape(3, 3)
        return st

    # ------------------------------------------------------------------ solve
    def _contact_map(self, side: str) -> np.ndarray:
        """Generalized forces (nv x 16) of unit contact coefficients of one foot."""
        st = self.state
        r = self._corners_local @ st.sole_rot[side].T  # corner offsets from the sole centre, world
        torque = cross_rows(r, self._edges16.T).T  # (3, 16)
        js = st.jac_sole[side]
        return js[:3].T @ self._edges16 + js[3:].T @ torque

    def solve(self, stance: tuple[str, ...], tasks: list[Task], foot_damping: float = 20.0) -> np.ndarray:
        """Torques (one per actuator, clipped to the limits) for the tasks with ``stance`` feet on the ground."""
        st, nv = self.state, self.nv
        maps = [self._contact_map(s) for s in stance]
        nf = 16 * len(stance)
        gen = np.hstack(maps) if maps else np.zeros((nv, 0))
        # the weighted least-squares rows, written into one array: [qdd | contact coefficients] = rhs
        n_rows = 6 + 6 * len(stance) + sum(t.jacobian.shape[0] for t in tasks) + nv + nf
        aq = np.zeros((n_rows, nv))
        af = np.zeros((n_rows, nf))
        b = np.zeros(n_rows)
        at = 0

        def add(jq: np.ndarray, jf: np.ndarray | None, rhs: np.ndarray, w: float) -> None:
            nonlocal at
            k = jq.shape[0]
            sw = np.sqrt(w)
            np.multiply(sw, jq, out=aq[at:at + k])
            if jf is not None:
                np.multiply(sw, jf, out=af[at:at + k])
            np.multiply(sw, rhs, out=b[at:at + k])
            at += k

        # floating base: M_b qdd + h_b - (Jc^T F)_b lambda = 0
        add(self.mass_matrix[:6], -gen[:6], -self.bias[:6], W_DYNAMICS)
        for s in stance:
            # stance foot does not accelerate (with a little velocity damping against creep)
            add(st.jac_sole[s], None, -st.sole_bias_acc[s] - foot_damping * st.sole_vel6[s], W_CONTACT)
        for t in tasks:
            add(t.jacobian, None, t.acc, t.weight)
        diag = np.arange(nv)
        aq[at + diag, diag] = np.sqrt(W_REG_QDD)  # the identity's rows, weighted (their right side is zero)
        at += nv
        if nf:
            diag = np.arange(nf)
            af[at + diag, diag] = np.sqrt(W_REG_FORCE)
        q, r = np.linalg.qr(aq)
        if nf:
            af_red = af - q @ (q.T @ af)
            b_red = b - q @ (q.T @ b)
            lam, _ = nnls(af_red, b_red, maxiter=20 * nf)
            qdd = np.linalg.solve(r, q.T @ (b - af @ lam))
        else:
            lam = np.zeros(0)
            qdd = np.linalg.solve(r, q.T @ b)
        gen_force = self.mass_matrix @ qdd + self.bias - gen @ lam
        for i, s in enumerate(stance):
            self.last_contact_force[s] = self._edges16 @ lam[16 * i:16 * (i + 1)]
        for s in FOOT_SIDES:
            if s not in stance:
                self.last_contact_force[s] = np.zeros(3)
        self.last_qdd = qdd
        tau = gen_force[self.act_dof] / self.act_gear
        return np.clip(tau, self.ctrl_lo, self.ctrl_hi)
