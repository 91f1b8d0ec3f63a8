"""The whole-body QP's fast paths give the plain NumPy formulation's numbers, to the bit.

The controller's per-tick solve is written for speed (LAPACK's QR called directly, the rows
kept between ticks, small vector algebra in Python floats). Simulated records depend on every
bit of it, so it is checked here against the formulation written the obvious way.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import nnls
from scipy.spatial.transform import Rotation

from sawbench.robots.default_biped.controller import wbc
from sawbench.sim.controller import Command
from sawbench.sim.registry import resolve_controller
from sawbench.sim.robot import SimRobot


def _plain_solve(w: wbc.WholeBodyController, stance, tasks, foot_damping=20.0) -> np.ndarray:
    st, nv = w.state, w.nv
    maps = []
    for s in stance:
        r = w._corners_local @ st.sole_rot[s].T
        torque = np.cross(r, w._edges16.T).T
        maps.append(st.jac_sole[s][:3].T @ w._edges16 + st.jac_sole[s][3:].T @ torque)
    nf = 16 * len(stance)
    gen = np.hstack(maps) if maps else np.zeros((nv, 0))
    rows_q, rows_f, rhs = [], [], []

    def add(jq, jf, b, weight):
        rows_q.append(np.sqrt(weight) * jq)
        rows_f.append(np.sqrt(weight) * (jf if jf is not None else np.zeros((jq.shape[0], nf))))
        rhs.append(np.sqrt(weight) * b)

    add(w.mass_matrix[:6], -gen[:6], -w.bias[:6], wbc.W_DYNAMICS)
    for s in stance:
        add(st.jac_sole[s], None, -st.sole_bias_acc[s] - foot_damping * st.sole_vel6[s], wbc.W_CONTACT)
    for t in tasks:
        add(t.jacobian, None, t.acc, t.weight)
    add(np.eye(nv), None, np.zeros(nv), wbc.W_REG_QDD)
    if nf:
        rows_q.append(np.zeros((nf, nv)))
        rows_f.append(np.sqrt(wbc.W_REG_FORCE) * np.eye(nf))
        rhs.append(np.zeros(nf))
    aq, af, b = np.vstack(rows_q), np.vstack(rows_f), np.concatenate(rhs)
    q, r = np.linalg.qr(aq)
    lam = nnls(af - q @ (q.T @ af), b - q @ (q.T @ b), maxiter=20 * nf)[0] if nf else np.zeros(0)
    qdd = np.linalg.solve(r, q.T @ (b - af @ lam))
    tau = (w.mass_matrix @ qdd + w.bias - gen @ lam)[w.act_dof] / w.act_gear
    return np.clip(tau, w.ctrl_lo, w.ctrl_hi)


def test_orientation_errors_are_numpys_column_cross_products_to_the_bit():
    rng = np.random.default_rng(3)
    for i in range(2000):
        rot = Rotation.from_rotvec(rng.normal(0, 0.3 if i % 2 else 3.0, 3)).as_matrix()
        if i % 5 == 0:
            rot[rng.integers(3), rng.integers(3)] = 0.0  # exact zeros: the signs of zero too
        yaw = rng.uniform(-4, 4)
        want = 0.5 * np.cross(rot.T, wbc.yaw_rotation(yaw).T).sum(axis=0)
        for got in (wbc.heading_error(rot, yaw), wbc.orientation_error(rot, wbc.yaw_rotation(yaw))):
            assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))


@pytest.mark.parametrize("command", [Command(), Command(vx_m_s=1.0), Command(yaw_rate_rad_s=0.5)],
                         ids=["stand", "walk", "turn"])
def test_the_solve_is_the_plain_formulation_to_the_bit(command):
    robot = SimRobot.from_profile("default-biped")
    controller = resolve_controller("default", robot)
    robot.reset(seed=2)
    controller.reset(robot.model, seed=2)
    w = controller.wbc
    seen = []
    real = w.solve

    def checked(stance, tasks, **kw):
        tau = real(stance, tasks, **kw)
        seen.append(len(stance))
        assert np.array_equal(tau, _plain_solve(w, stance, tasks, **kw)), f"tick {len(seen)}, stance {stance}"
        return tau

    w.solve = checked
    for _ in range(400):
        robot.step(controller.act(robot.observation(), command), 2)
    assert len(seen) == 400 and (command.is_stand or 1 in seen)  # single support reached when walking
