"""SimRobot and the drive laws, on a tiny model whose numbers can be worked out by hand."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sawbench.errors import SimulationError
from sawbench.sim.drives import PDDrive, TorqueDrive
from sawbench.sim.robot import SimRobot
from sawbench.sim.variation import Variation

sys.path.insert(0, str(Path(__file__).resolve().parent))
import toy_robots as toys  # noqa: E402  (hopper2: the tiny hand-checkable model)

XML = toys.HOPPER2_XML


def make(tmp_path, rope="{site: rope}", actuation="{mode: torque}", yaw=0.0, variation=None, xml=XML) -> SimRobot:
    return SimRobot.from_profile(toys.write_hopper2(tmp_path, rope, actuation, yaw, xml), variation)


PD = "{mode: pd, kp: [50, 60], kd: [2, 3]}"


# -- drive laws, against the formulas ------------------------------------------------------

def test_pd_drive_torque_is_kp_and_kd_terms_limited():
    d = PDDrive([0, 1], [0, 1], gear=[10, 10], ctrl_low=[-3, -3], ctrl_high=[3, 3], kp=[50, 60], kd=[2, 3])
    q, qd = np.array([0.1, -0.2]), np.array([1.0, -2.0])
    u = d.ctrl(np.array([0.3, 0.0]), q, qd, np.zeros(2))
    # 50*(0.3-0.1) - 2*1 = 8 N·m -> ctrl 0.8; 60*(0+0.2) - 3*(-2) = 18 N·m -> 1.8
    np.testing.assert_allclose(u, [0.8, 1.8])
    np.testing.assert_allclose(d.torque_nm, [8.0, 18.0])
    u = d.ctrl(np.array([5.0, -5.0]), q, qd, np.zeros(2))   # beyond the 30 N·m limit
    np.testing.assert_allclose(u, [3.0, -3.0])
    np.testing.assert_allclose(d.torque_nm, [30.0, -30.0])


def test_kd_as_joint_damping_leaves_kd_out_of_ctrl_but_reports_it():
    d = PDDrive([0], [0], gear=[10], ctrl_low=[-3], ctrl_high=[3], kp=[50], kd=[2], kd_as_joint_damping=True)
    u = d.ctrl(np.array([0.3]), np.array([0.1]), np.array([1.0]), np.zeros(1))
    np.testing.assert_allclose(u, [1.0])                  # 50*0.2 / 10
    np.testing.assert_allclose(d.torque_nm, [10.0 - 2.0])  # the damper's -kd*qd counts


def test_delay_ring_buffer_applies_command_from_k_minus_delay():
    d = TorqueDrive([0], [0], gear=[1], ctrl_low=[-100], ctrl_high=[100], delay_steps=3)
    applied = [float(d.ctrl(np.array([k + 1.0]), np.zeros(1), np.zeros(1), np.zeros(1))[0]) for k in range(6)]
    assert applied == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]
    d.reset()
    assert float(d.ctrl(np.array([9.0]), np.zeros(1), np.zeros(1), np.zeros(1))[0]) == 0.0


def test_speed_torque_limit_only_on_positive_side():
    wmax = 100.0
    d = PDDrive([0], [0], gear=[1], ctrl_low=[-2], ctrl_high=[2], kp=[1000], kd=[0], max_motor_speed_rad_s=[wmax])
    for w, expected_upper in [(0.0, 2.0), (50.0, 2.0), (75.0, 1.0), (-75.0, 1.0), (100.0, 0.0), (150.0, 0.0)]:
        # upper = clip(2c - 2c/wmax*|w|, 0, c) with c = 2
        up = d.ctrl(np.array([1.0]), np.zeros(1), np.zeros(1), np.array([w]))[0]
        down = d.ctrl(np.array([-1.0]), np.zeros(1), np.zeros(1), np.array([w]))[0]
        assert up == pytest.approx(expected_upper)
        assert down == pytest.approx(-2.0)


# -- the robot ----------------------------------------------------------------------------

def test_reset_pose_yaw_mass_and_feet(tmp_path):
    r = make(tmp_path, yaw=0.7)
    assert r.base_yaw() == pytest.approx(0.7)
    np.testing.assert_allclose(r.base_position(), [0, 0, 0.515])
    assert r.mass_kg == pytest.approx(8 + 2 * 1 + 2 * 0.5)
    pts = r.foot_points()["left"]
    # the sole box's corners, rotated by the yaw: half-diagonal in xy of 0.08 x 0.04
    centre = pts.mean(axis=0)
    np.testing.assert_allclose(np.linalg.norm(pts[:, :2] - centre[:2], axis=1), math.hypot(0.08, 0.04))
    assert pts[:, 2].max() - pts[:, 2].min() == pytest.approx(0.02)
    assert r.fall_reason() is None


def test_rope_at_body_and_height_and_force_moment(tmp_path):
    r = make(tmp_path, rope="{body: base, height_m: 0.75}")
    np.testing.assert_allclose(r.rope_point(), [0, 0, 0.75], atol=1e-12)
    r.set_external_force(np.array([20.0, 0, 0]))
    com = r.data.xipos[r.base_id]
    arm = np.array([0, 0, 0.75]) - com
    np.testing.assert_allclose(r.data.xfrc_applied[r.base_id], [20, 0, 0, *np.cross(arm, [20, 0, 0])])
    r.set_external_force(None)
    assert not r.data.xfrc_applied.any()


def test_pull_moves_robot_along_force(tmp_path):
    r = make(tmp_path, actuation=PD)
    r.reset(0)
    r.set_external_force(np.array([0.0, 30.0, 0.0]))
    r.step(np.zeros(2), 100)
    assert r.base_position()[1] > 0.005


def test_drive_torque_matches_actuator_force_in_torque_mode(tmp_path):
    r = make(tmp_path)
    r.reset(0)
    r.step(np.array([2.0, -1.0]), 3)
    np.testing.assert_allclose(r.drive_torque_nm(), [2.0, -1.0])
    np.testing.assert_allclose(r.data.qfrc_actuator[r.qvel_idx], [2.0, -1.0])


def test_recorded_pd_torque_is_the_law_of_each_step(tmp_path):
    # τ = kp·(s − q) − kd·q̇ with q, q̇ at the start of each step, limited to the ctrl range × gear
    r = make(tmp_path, actuation=PD)
    r.reset(0)
    targets = np.array([0.3, -0.3])
    r.step(targets, 5)                       # moving, so the damper term is not zero
    q0, qd0 = r.data.qpos[r.qpos_idx].copy(), r.data.qvel[r.qvel_idx].copy()
    torque, qvel = r.step(targets, 1, record=True)
    kp, kd, gear = np.array([50.0, 60.0]), np.array([2.0, 3.0]), np.array([10.0, 10.0])
    want = np.clip(kp * (targets - q0) - kd * qd0, -3 * gear, 3 * gear)
    assert np.abs(kd * qd0).max() > 1e-6
    np.testing.assert_allclose(torque[0], want, rtol=1e-12)
    np.testing.assert_array_equal(qvel[1], r.joint_velocity_rad_s())
    assert np.abs(qvel[1]).max() > 0


def test_fall_by_height_tilt_and_contact(tmp_path):
    r = make(tmp_path)
    r.reset(0)
    r.data.qpos[2] = 0.3
    mujoco.mj_forward(r.model, r.data)
    assert "base height 0.300 m" in r.fall_reason()
    r.reset(0)
    r.data.qpos[3:7] = [math.cos(0.4), math.sin(0.4), 0, 0]   # 45.8 deg roll
    r.data.qpos[2] = 0.8
    mujoco.mj_forward(r.model, r.data)
    assert "tilt 45.8 deg" in r.fall_reason()
    r.reset(0)
    r.data.qpos[2] = 0.1                                  # torso box in the floor
    r.data.qpos[3:7] = [1, 0, 0, 0]
    r.profile.fall.base_height_min_m = None
    mujoco.mj_forward(r.model, r.data)
    # torso box bottom at 0 and both legs below the floor; the soles are feet
    assert r.fall_reason() == "non-foot body touching the floor: base, lleg, rleg"


def test_blow_up_is_a_simulation_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # MuJoCo appends its warning to ./MUJOCO_LOG.TXT
    r = make(tmp_path)
    r.reset(0)
    r.data.qvel[:] = np.nan
    with pytest.raises(SimulationError, match="unstable"):
        r.step(np.zeros(2), 2)
    with pytest.raises(SimulationError, match="shape"):
        r.step(np.zeros(3), 1)


def test_variation_draw_is_seeded_and_applied(tmp_path):
    settings = {"friction_range": (0.5, 1.5), "mass_scale_range": (0.9, 1.1), "delay_steps_range": (1, 3),
                "init_qpos_noise": 0.01}
    a, b, c = Variation.draw(settings, 3), Variation.draw(settings, 3), Variation.draw(settings, 4)
    assert a == b and a != c
    assert 0.5 <= a.friction_scale <= 1.5 and 0.9 <= a.mass_scale <= 1.1 and a.delay_steps in (1, 2, 3)
    assert Variation.from_dict(a.as_dict()) == a
    rng = np.random.default_rng(3)   # the same draws, by hand
    assert a.friction_scale == rng.uniform(0.5, 1.5) and a.mass_scale == rng.uniform(0.9, 1.1)
    r = make(tmp_path, variation=a)
    assert r.mass_kg == pytest.approx(11.0 * a.mass_scale)
    floor = r.model.geom("floor").id
    assert r.model.geom_friction[floor, 0] == pytest.approx(1.0 * a.friction_scale)
    assert r.drive.delay_steps == a.delay_steps
    r.reset(5)
    q1 = r.data.qpos[r.qpos_idx].copy()
    r.reset(5)
    np.testing.assert_array_equal(q1, r.data.qpos[r.qpos_idx])
    assert np.abs(q1).max() > 0   # noise was added to the joints


def test_set_pd_gains_on_torque_robot_is_refused(tmp_path):
    from sawbench.errors import ValidationError
    with pytest.raises(ValidationError, match="torque-driven"):
        make(tmp_path).set_pd_gains(1, 1)


# -- instability warnings and reuse ---------------------------------------------------------

def unlimited(tmp_path) -> SimRobot:
    """The hopper with unlimited motors (any torque gets through)."""
    return make(tmp_path, xml=XML.replace('ctrllimited="true" ctrlrange="-3 3"', 'ctrllimited="false"'))


@pytest.mark.parametrize("record", [True, False])
def test_bad_ctrl_warning_is_a_simulation_error(tmp_path, monkeypatch, record):
    monkeypatch.chdir(tmp_path)   # MuJoCo appends its warning to ./MUJOCO_LOG.TXT
    r = unlimited(tmp_path)
    # record=False: torque drive stepped in one mj_step call
    r.step(np.zeros(2), 5, record)
    # 1e12 N·m / gear 10 = 1e11 > mjMAXVAL (1e10): MuJoCo zeroes all ctrl and goes on
    # with a warning; the state itself stays finite.
    with pytest.raises(SimulationError, match="mjWARN_BADCTRL"):
        r.step(np.array([1e12, 0.0]), 5, record)
    assert np.isfinite(r.data.qpos).all()
    assert r.data.warning[mujoco.mjtWarning.mjWARN_BADCTRL].number == 5


def test_bad_qacc_warning_is_a_simulation_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = unlimited(tmp_path)
    # 1e9 N·m on a leg of ~0.02 kg·m² gives |qacc| ~ 1e11 > mjMAXVAL: MuJoCo resets the
    # state to qpos0 and carries on.
    with pytest.raises(SimulationError, match="mjWARN_BADQACC"):
        r.step(np.array([1e9, 0.0]), 3)
    r.reset(0)                    # a reset clears the warnings: the robot is usable again
    r.step(np.zeros(2), 3)


def test_blow_up_in_an_episode_is_a_numerical_trial_error(tmp_path, monkeypatch):
    from sawbench.sim.procedures import Episode, TrialError
    monkeypatch.chdir(tmp_path)

    class Huge:
        rate_hz = 100.0

        def reset(self, model, seed):
            pass

        def act(self, obs, command):
            return np.array([1e9, -1e9]) if obs.time_s > 0.045 else np.zeros(2)

    ep = Episode(unlimited(tmp_path), Huge(), seed=0)
    with pytest.raises(TrialError) as info:
        ep.run(100)
    assert info.value.kind == "numerical" and "mjWARN_BADQACC" in str(info.value)
    assert info.value.time_s == pytest.approx(0.05)   # the start of the period that blew up


def test_set_variation_equals_a_fresh_robot(tmp_path):
    act = "{mode: pd, kp: [50, 60], kd: [2, 3], delay_steps: 1}"
    first = Variation(seed=1, friction_scale=1.3, mass_scale=1.1, delay_steps=4, init_qpos_noise=0.02)
    second = Variation(seed=2, friction_scale=0.7, mass_scale=0.9, delay_steps=2, init_qpos_noise=0.01)
    reused = make(tmp_path, actuation=act, variation=first)
    reused.step(np.array([0.2, -0.2]), 50)          # some history to be forgotten
    reused.set_variation(second)
    fresh = make(tmp_path, actuation=act, variation=second)
    for name in ("geom_friction", "body_mass", "body_inertia", "dof_damping"):
        np.testing.assert_array_equal(getattr(reused.model, name), getattr(fresh.model, name), err_msg=name)
    assert reused.drive.delay_steps == fresh.drive.delay_steps == 1 + 2
    assert reused.mass_kg == fresh.mass_kg == pytest.approx(11.0 * 0.9)
    assert reused.variation == second
    # ... and the same trial on both is the same trajectory, bit for bit
    for r in (reused, fresh):
        r.reset(7)
        r.set_external_force(np.array([5.0, 0, 0]))
        for k in range(30):
            r.step(np.array([0.3 * math.sin(k / 5), -0.2]), 4)
    np.testing.assert_array_equal(reused.data.qpos, fresh.data.qpos)
    np.testing.assert_array_equal(reused.drive_torque_nm(), fresh.drive_torque_nm())
    # back to neutral: the compiled model, not the first variation compounded
    reused.set_variation(None)
    np.testing.assert_array_equal(reused.model.body_mass, make(tmp_path, actuation=act).model.body_mass)
    assert reused.drive.delay_steps == 1


def test_set_variation_keeps_gains_a_controller_set(tmp_path):
    r = make(tmp_path, actuation="{mode: pd, kp: [50, 60], kd: [2, 3], kd_as_joint_damping: true}")
    r.set_pd_gains([10, 20], [0.5, 0.7])
    r.set_variation(Variation(seed=3, mass_scale=1.2))
    assert r.drive.kp.tolist() == [10, 20]
    np.testing.assert_array_equal(r.model.dof_damping[r.qvel_idx], [0.5, 0.7])


def test_mass_variation_keeps_the_centre_of_mass_right():
    """Scaled link masses must carry MuJoCo's derived constants along (subtree masses)."""
    import mujoco
    from sawbench.sim.robot import SimRobot
    from sawbench.sim.variation import Variation

    robot = SimRobot.from_profile("default-biped", variation=Variation(mass_scale=1.03))
    robot.data.qpos[0] += 5.0  # far from the origin, where a stale subtree mass shows most
    mujoco.mj_forward(robot.model, robot.data)
    m, d = robot.model, robot.data
    com = (m.body_mass[1:, None] * d.xipos[1:]).sum(axis=0) / m.body_mass[1:].sum()
    assert np.allclose(d.subtree_com[0], com, atol=1e-9)
    robot.set_variation(Variation())  # back to nominal masses: constants follow again
    robot.data.qpos[0] += 5.0
    mujoco.mj_forward(m, d)
    com = (m.body_mass[1:, None] * d.xipos[1:]).sum(axis=0) / m.body_mass[1:].sum()
    assert np.allclose(d.subtree_com[0], com, atol=1e-9)
