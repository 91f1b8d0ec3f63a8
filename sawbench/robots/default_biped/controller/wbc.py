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

This runs at every control tick of every simulated trial of the default biped, so it is
written for speed without changing a bit of its result: LAPACK's QR (``dgeqrf``/``dorgqr``,
what ``numpy.linalg.qr`` calls) and a triangular back substitution are called directly, the
row arrays of each problem shape are kept between ticks, and 3-vector algebra is done in
Python floats. ``tests/robots/test_wbc_numerics.py`` checks it against the plain NumPy
formulation to the bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.linalg.lapack import dgeqrf, dorgqr, dtrtrs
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


#: Row orders of the cross product: (1, 2, 0) and (2, 0, 1).
_NEXT = np.array([1, 2, 0])
_AFTER = np.array([2, 0, 1])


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


def _half_column_cross_sum(a: list, b: list) -> np.ndarray:
    """0.5 * (a[:, 0] x b[:, 0] + a[:, 1] x b[:, 1] + a[:, 2] x b[:, 2]) of nested 3 x 3 lists."""
    s0 = s1 = s2 = None
    for j in range(3):
        a0, a1, a2 = a[0][j], a[1][j], a[2][j]
        b0, b1, b2 = b[0][j], b[1][j], b[2][j]
        c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
        if s0 is None:
            s0, s1, s2 = c0, c1, c2
        else:
            s0, s1, s2 = s0 + c0, s1 + c1, s2 + c2
    return np.array([0.5 * s0, 0.5 * s1, 0.5 * s2])


def orientation_error(rot: np.ndarray, rot_des: np.ndarray) -> np.ndarray:
    """World-frame rotation vector (small-angle form) that turns ``rot`` towards ``rot_des``:
    half the sum of the cross products of their matching columns.

    In Python floats: it is called twice a tick on 3 x 3 matrices, where NumPy's cost per
    call is most of the time; the products and sums are the same IEEE doubles in the same
    order as ``0.5 * np.cross(rot.T, rot_des.T).sum(axis=0)``.
    """
    return _half_column_cross_sum(rot.tolist(), rot_des.tolist())


def heading_error(rot: np.ndarray, yaw: float) -> np.ndarray:
    """:func:`orientation_error` towards :func:`yaw_rotation` of ``yaw`` (rad), without the matrix."""
    c, s = float(np.cos(yaw)), float(np.sin(yaw))
    return _half_column_cross_sum(rot.tolist(), [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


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
        self._layouts: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._gen = {n: np.zeros((nv, 16 * n)) for n in (0, 1, 2)}  # contact maps, by stance feet
        self._edges_after = self._edges16[_AFTER]  # rows (e2, e0, e1)
        self._edges_next = self._edges16[_NEXT]  # rows (e1, e2, e0)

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
        np.matmul(st.jac_com, qvel, out=st.com_vel)
        st.pelvis_pos[:] = qpos[:3]
        st.pelvis_vel[:] = qvel[:3]
        st.pelvis_rot[:] = d.xmat[self._pelvis_id].reshape(3, 3)
        # Free joint: angular velocity dofs 3:6 are in the body frame (the other columns stay 0).
        st.jac_pelvis_rot[:, 3:6] = st.pelvis_rot
        np.matmul(st.pelvis_rot, qvel[3:6], out=st.pelvis_angvel)
        for side in FOOT_SIDES:
            sid = self._sole_ids[side]
            js = st.jac_sole[side]
            mujoco.mj_jacSite(m, d, js[:3], js[3:], sid)  # written into the rows of the 6 x nv Jacobian
            mujoco.mj_jacDot(m, d, self._jdp, self._jdr, d.site_xpos[sid], m.site_bodyid[sid])
            np.matmul(js, qvel, out=st.sole_vel6[side])
            bias = st.sole_bias_acc[side]
            np.matmul(self._jdp, qvel, out=bias[:3])
            np.matmul(self._jdr, qvel, out=bias[3:])
            st.sole_pos[side][:] = d.site_xpos[sid]
            st.sole_rot[side][:] = d.site_xmat[sid].reshape(3, 3)
        return st

    # ------------------------------------------------------------------ solve
    def _layout(self, n_stance: int, task_rows: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The row arrays ``[qdd | contact coefficients] = rhs`` of one problem shape, made once.

        The rows of the regularisation (a weighted identity, right side zero) and the zeros
        stay; :meth:`solve` overwrites the dynamics, contact and task rows at every tick.
        """
        key = (n_stance, task_rows)
        arrays = self._layouts.get(key)
        if arrays is None:
            nv, nf = self.nv, 16 * n_stance
            at = 6 + 6 * n_stance + sum(task_rows)
            aq = np.zeros((at + nv + nf, nv))
            af = np.zeros((at + nv + nf, nf))
            b = np.zeros(at + nv + nf)
            diag = np.arange(nv)
            aq[at + diag, diag] = math.sqrt(W_REG_QDD)
            diag = np.arange(nf)
            af[at + nv + diag, diag] = math.sqrt(W_REG_FORCE)
            arrays = self._layouts[key] = (aq, af, b)
        return arrays

    def _contact_map(self, side: str, out: np.ndarray) -> None:
        """Generalized forces (nv x 16) of unit contact coefficients of one foot, into ``out``."""
        st = self.state
        r = self._corners_local @ st.sole_rot[side].T  # corner offsets from the sole centre, world
        rt = r.T
        # torque = r x edge, row by row: (r1 e2 - r2 e1, r2 e0 - r0 e2, r0 e1 - r1 e0)
        torque = rt[_NEXT] * self._edges_after - rt[_AFTER] * self._edges_next
        js = st.jac_sole[side]
        np.add(js[:3].T @ self._edges16, js[3:].T @ torque, out=out)

    def solve(self, stance: tuple[str, ...], tasks: list[Task], foot_damping: float = 20.0) -> np.ndarray:
        """Torques (one per actuator, clipped to the limits) for the tasks with ``stance`` feet on the ground."""
        st, nv = self.state, self.nv
        nf = 16 * len(stance)
        gen = self._gen[len(stance)]
        for i, s in enumerate(stance):
            self._contact_map(s, gen[:, 16 * i:16 * (i + 1)])
        aq, af, b = self._layout(len(stance), tuple(t.jacobian.shape[0] for t in tasks))
        # floating base: M_b qdd + h_b - (Jc^T F)_b lambda = 0
        sw = math.sqrt(W_DYNAMICS)
        np.multiply(sw, self.mass_matrix[:6], out=aq[:6])
        np.multiply(-sw, gen[:6], out=af[:6])
        np.multiply(-sw, self.bias[:6], out=b[:6])
        at = 6
        sw = math.sqrt(W_CONTACT)
        for s in stance:
            # stance foot does not accelerate (with a little velocity damping against creep)
            np.multiply(sw, st.jac_sole[s], out=aq[at:at + 6])
            np.multiply(sw, -st.sole_bias_acc[s] - foot_damping * st.sole_vel6[s], out=b[at:at + 6])
            at += 6
        for t in tasks:
            k = t.jacobian.shape[0]
            sw = math.sqrt(t.weight)
            np.multiply(sw, t.jacobian, out=aq[at:at + k])
            np.multiply(sw, t.acc, out=b[at:at + k])
            at += k
        # aq = q r (LAPACK's Householder QR, as numpy.linalg.qr computes it)
        h, tau_h, _, _ = dgeqrf(aq)
        q, _, _ = dorgqr(h, tau_h)
        q = np.ascontiguousarray(q)  # in numpy's order, so the products below round as they did
        if nf:
            af_red = af - q @ (q.T @ af)
            b_red = b - q @ (q.T @ b)
            lam, _ = nnls(af_red, b_red, maxiter=20 * nf)
            rhs = q.T @ (b - af @ lam)
        else:
            lam = np.zeros(0)
            rhs = q.T @ b
        qdd, info = dtrtrs(h[:nv], rhs)  # back substitution in r (the upper triangle of h)
        if info:
            raise np.linalg.LinAlgError("singular whole-body problem")
        gen_force = self.mass_matrix @ qdd + self.bias - gen @ lam
        for i, s in enumerate(stance):
            self.last_contact_force[s] = self._edges16 @ lam[16 * i:16 * (i + 1)]
        for s in FOOT_SIDES:
            if s not in stance:
                self.last_contact_force[s] = np.zeros(3)
        self.last_qdd = qdd
        tau = gen_force[self.act_dof] / self.act_gear
        return np.minimum(np.maximum(tau, self.ctrl_lo), self.ctrl_hi)  # np.clip's values, without its cost
