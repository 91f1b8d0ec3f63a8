"""The drive laws as SimRobot steps them, against a plain per-step implementation.

The reference below is the drive law written the obvious way (one physics step at a
time, fresh arrays, a deque for the delay), as the profile documentation states it.
SimRobot's stepping (views bound once, buffers, a delay tape, torques worked out after
the steps) must give the same trajectory bit for bit, across controller periods shorter
and longer than the delay.
"""
from __future__ import annotations

import sys
from collections import deque
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sawbench.errors import ValidationError
from sawbench.sim.drives import PDDrive
from sawbench.sim.robot import SimRobot

sys.path.insert(0, str(Path(__file__).resolve().parent))
import toy_robots as toys  # noqa: E402  (the leg: see toy_robots.py)

XML = toys.LEG_XML


def make(tmp_path, actuation: str) -> SimRobot:
    return SimRobot.from_profile(toys.write_leg(tmp_path, actuation))


def reference_run(robot: SimRobot, targets_seq, substeps: int, *, mode: str, kp=None, kd=None,
                  delay: int = 0, damping_as_joint: bool = False, speed_limit: bool = False,
                  force=None):
    """The drive law, step by step, on ``robot``'s model and data; returns per period
    (qpos, qvel, ctrl, torque of the period's last step)."""
    m, d = robot.model, robot.data
    ids, qi, vi = robot.actuator_ids, robot.qpos_idx, robot.qvel_idx
    gear = m.actuator_gear[ids, 0]
    low, high = m.actuator_ctrlrange[ids, 0], m.actuator_ctrlrange[ids, 1]
    wmax = m.actuator_user[ids, 0] * 2 * np.pi / 60
    pending = deque(np.zeros(len(ids)) for _ in range(delay))
    out = []
    for targets in targets_seq:
        for _ in range(substeps):
            q, qd = d.qpos[qi], d.qvel[vi]
            if mode == "torque":
                u = targets / gear
                torque_damping = 0.0
            else:
                tau = kp * (targets - q)
                if not damping_as_joint:
                    tau = tau - kd * qd
                u = tau / gear
                if speed_limit:
                    c = high
                    upper = np.clip(2 * c - (2 * c / wmax) * np.abs(d.actuator_velocity[ids]), 0.0, c)
                    u = np.minimum(u, upper)
                torque_damping = kd * qd if damping_as_joint else 0.0
            u = np.minimum(np.maximum(u, low), high)
            pending.append(u)
            applied = pending.popleft()
            d.ctrl[ids] = applied
            torque = applied * gear - torque_damping
            if force is not None:
                robot._force = force
                robot._apply_force()
            mujoco.mj_step(m, d)
        out.append((d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), torque.copy()))
    return out


def robot_run(robot: SimRobot, targets_seq, substeps: int, force=None, record: bool = False):
    if force is not None:
        robot.set_external_force(force)
    out = []
    for targets in targets_seq:
        robot.step(targets, substeps, record)
        d = robot.data
        out.append((d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), robot.drive_torque_nm()))
    robot.set_external_force(None)
    return out


def targets_for(n_act: int, periods: int, amplitude: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-amplitude, amplitude, n_act) for _ in range(periods)]


def assert_same(a, b):
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b)):
        for name, u, v in zip(("qpos", "qvel", "ctrl", "torque"), x, y):
            np.testing.assert_array_equal(u, v, err_msg=f"period {k}: {name}")


PD_CASES = [
    # (actuation, reference keyword arguments)
    ("{mode: pd, kp: [30, 20, 5], kd: [1.0, 0.8, 0.2]}", dict(kp=np.array([30, 20, 5.]), kd=np.array([1.0, 0.8, 0.2]))),
    ("{mode: pd, kp: [30, 20, 5], kd: [1.0, 0.8, 0.2], delay_steps: 3}",
     dict(kp=np.array([30, 20, 5.]), kd=np.array([1.0, 0.8, 0.2]), delay=3)),
    ("{mode: pd, kp: [30, 20, 5], kd: [1.0, 0.8, 0.2], delay_steps: 6, kd_as_joint_damping: true, "
     "speed_torque_limit: true}",
     dict(kp=np.array([30, 20, 5.]), kd=np.array([1.0, 0.8, 0.2]), delay=6, damping_as_joint=True,
          speed_limit=True)),
    ("{mode: pd, kp: [30, 20, 5], kd: [1.0, 0.8, 0.2], delay_steps: 1, speed_torque_limit: true}",
     dict(kp=np.array([30, 20, 5.]), kd=np.array([1.0, 0.8, 0.2]), delay=1, speed_limit=True)),
]


@pytest.mark.parametrize("record", [True, False])
@pytest.mark.parametrize("substeps", [1, 2, 7])
@pytest.mark.parametrize("case", range(len(PD_CASES)))
def test_pd_stepping_matches_the_plain_law_bit_for_bit(tmp_path, case, substeps, record):
    actuation, kwargs = PD_CASES[case]
    seq = targets_for(3, 40, 1.2)
    fast = make(tmp_path, actuation)
    # two stepping loops: with and without per-step records
    got = robot_run(fast, seq, substeps, record=record)
    ref_robot = make(tmp_path, actuation)
    want = reference_run(ref_robot, seq, substeps, mode="pd", **kwargs)
    assert_same(got, want)
    assert np.abs(got[-1][0] - got[0][0]).max() > 0.1       # the leg really moved


def test_speed_limit_bites_in_the_compared_run(tmp_path):
    # Without the limit the same run differs, so the comparison above covers it.
    actuation = PD_CASES[2][0]
    seq = targets_for(3, 40, 1.2)
    limited = robot_run(make(tmp_path, actuation), seq, 7)
    free = robot_run(make(tmp_path, actuation.replace("speed_torque_limit: true", "speed_torque_limit: false")), seq, 7)
    assert not np.array_equal(limited[-1][0], free[-1][0])


def test_subset_of_actuators_and_external_force(tmp_path):
    actuation = "{mode: pd, kp: [30, 20], kd: [1.0, 0.8], delay_steps: 2, actuators: [knee, hip]}"
    seq = targets_for(2, 30, 1.0, seed=4)
    force = np.array([3.0, 1.0, 0.0])
    fast = make(tmp_path, actuation)
    got = robot_run(fast, seq, 5, force)
    want = reference_run(make(tmp_path, actuation), seq, 5, mode="pd", kp=np.array([30, 20.]),
                         kd=np.array([1.0, 0.8]), delay=2, force=force)
    assert_same(got, want)
    assert all(x[2][2] == 0.0 for x in got)                  # the ankle is not driven


@pytest.mark.parametrize("record", [True, False])
def test_undelayed_torque_drive_in_one_mujoco_call_matches(tmp_path, record):
    seq = targets_for(3, 30, 25.0, seed=2)
    fast = make(tmp_path, "{mode: torque}")
    # record=False: the n physics steps run in one mj_step call
    got = robot_run(fast, seq, 8, record=record)
    want = reference_run(make(tmp_path, "{mode: torque}"), seq, 8, mode="torque")
    assert_same(got, want)
    # torque = the limited command times the gear: 25 N·m on the hip exceeds 2 × 10
    assert np.abs(got[-1][3][0]) <= 20.0


def test_recorded_steps_are_the_samples_of_single_steps(tmp_path):
    # step(..., record=True) hands back, for a whole controller period, the torque of every
    # physics step and the velocity after it: what stepping one step at a time shows.
    actuation = "{mode: pd, kp: [30, 20, 5], kd: [1.0, 0.8, 0.2], delay_steps: 3}"
    single, batched = make(tmp_path, actuation), make(tmp_path, actuation)
    one_by_one, recorded = [], []
    for targets in targets_for(3, 20, 1.0, seed=1):
        for _ in range(4):
            single.step(targets, 1)
            one_by_one.append((single.drive_torque_nm(), single.joint_velocity_rad_s()))
        torque, qvel = batched.step(targets, 4, record=True)
        assert torque.shape == (4, 3) and qvel.shape == (5, 3)
        recorded += [(torque[k].copy(), qvel[k + 1].copy()) for k in range(4)]
    for k, ((t1, v1), (t2, v2)) in enumerate(zip(one_by_one, recorded)):
        np.testing.assert_array_equal(t1, t2, err_msg=f"step {k}: torque")
        np.testing.assert_array_equal(v1, v2, err_msg=f"step {k}: velocity")
    assert np.abs(np.array([t for t, _ in recorded])).max() > 0.1      # the drive really pushed
    assert batched.step(np.zeros(3), 10) is None


def test_delay_carries_over_reset_and_set_delay(tmp_path):
    d = PDDrive([0], [0], gear=[1], ctrl_low=[-100], ctrl_high=[100], kp=[1], kd=[0], delay_steps=2)
    seen = [float(d.ctrl(np.array([k + 1.0]), np.zeros(1), np.zeros(1), np.zeros(1))[0]) for k in range(4)]
    assert seen == [0.0, 0.0, 1.0, 2.0]
    d.set_delay(0)
    assert float(d.ctrl(np.array([7.0]), np.zeros(1), np.zeros(1), np.zeros(1))[0]) == 7.0
    with pytest.raises(ValueError):
        d.set_delay(-1)


def test_speed_limit_needs_a_finite_torque_limit(tmp_path):
    path = toys.write_leg(tmp_path, "{mode: pd, kp: 1, kd: 0, speed_torque_limit: true}",
                          xml=XML.replace('ctrllimited="true" ctrlrange="-2 2"', 'ctrllimited="false"'))
    with pytest.raises(ValidationError, match="finite torque limit"):
        SimRobot.from_profile(path)


@pytest.mark.parametrize("kd_as_joint_damping", [True, False])
def test_paired_speed_limited_law_equals_the_plain_order(kd_as_joint_damping):
    # The speed-limited law works on the setpoint error and the limit as one 2-row array
    # and applies the limits in another (equivalent) order: same bits as the plain one.
    rng = np.random.default_rng(5)
    n = 6
    d = PDDrive(np.arange(n), np.arange(n), gear=rng.uniform(5, 50, n), ctrl_low=-rng.uniform(0.5, 3, n),
                ctrl_high=rng.uniform(0.5, 3, n), kp=rng.uniform(10, 300, n), kd=rng.uniform(0.5, 10, n),
                kd_as_joint_damping=kd_as_joint_damping, max_motor_speed_rad_s=rng.uniform(50, 200, n))
    assert d._command == d._command_paired
    paired, plain = np.empty(n), np.empty(n)
    bites = 0
    for _ in range(2000):
        targets, q, qd = rng.normal(0, 0.3, n), rng.normal(0, 0.3, n), rng.normal(0, 5, n)
        w = rng.normal(0, 150, n) * rng.integers(0, 2, n)     # half of them at rest
        d._command_paired(paired, targets, q, qd, w)
        d._command_plain(plain, targets, q, qd, w)
        np.testing.assert_array_equal(paired, plain)
        bites += int(np.sum((paired > 0) & (paired < d.ctrl_high) & (np.abs(w) > d.max_motor_speed / 2)))
    assert bites > 100     # the speed limit was the active bound in many of the cases
    # a positive lower command limit falls back to the plain order
    d2 = PDDrive([0], [0], gear=[1], ctrl_low=[0.1], ctrl_high=[2], kp=[1], kd=[0], max_motor_speed_rad_s=[10])
    assert d2._command == d2._command_plain
