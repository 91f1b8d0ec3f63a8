"""Torque limits: the tightest of actuatorfrcrange, forcerange, ctrlrange × gear and torque_limit_nm.

Each source is made the binding one on one joint of the toy leg, and the torque the drive
reports is compared with what MuJoCo itself applies (``qfrc_actuator``).
"""
from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sawbench.sim.checker import check_controller
from sawbench.sim.limits import torque_limits
from sawbench.sim.setup_check import check_targets
from sawbench.sim.robot import SimRobot

sys.path.insert(0, str(Path(__file__).resolve().parent))
import toy_robots as toys  # noqa: E402

# ctrlrange × gear: hip ±20, knee ±30, ankle ±5 N·m. Made tighter: the hip's actuator force
# to ±1.2 (×10 = ±12 N·m), the knee's joint-side actuator torque to ±12 N·m, the ankle by
# the profile's torque_limit_nm to 3 N·m.
TIGHT_XML = (toys.LEG_XML
             .replace('<joint name="knee" type="hinge" axis="0 1 0" damping="0.2"/>',
                      '<joint name="knee" type="hinge" axis="0 1 0" damping="0.2" actuatorfrcrange="-12 12"/>')
             .replace('<motor name="hip" joint="hip" gear="10" ctrllimited="true" ctrlrange="-2 2"',
                      '<motor name="hip" joint="hip" gear="10" ctrllimited="true" ctrlrange="-2 2" '
                      'forcelimited="true" forcerange="-1.2 1.2"'))
ACTUATION = "{mode: pd, kp: 1000, kd: 0, torque_limit_nm: [50, 50, 3]}"


class Far:
    """Asks every joint for a setpoint far away, so every drive saturates."""

    rate_hz = 100.0

    def __init__(self, sign: float = 1.0):
        self.sign = sign

    def reset(self, model, seed):
        pass

    def act(self, obs, command):
        return np.full(3, 2.0 * self.sign)


def test_the_tightest_limit_applies_and_is_what_mujoco_applies(tmp_path):
    assert TIGHT_XML.count("actuatorfrcrange") == 1 and TIGHT_XML.count("forcerange=") == 1
    robot = SimRobot.from_profile(toys.write_leg(tmp_path, ACTUATION, xml=TIGHT_XML))
    lim = robot.torque_limits
    assert lim.high_nm.tolist() == pytest.approx([12.0, 12.0, 3.0])
    assert lim.low_nm.tolist() == pytest.approx([-12.0, -12.0, -3.0])
    assert lim.high_nm_source == ["forcerange", "actuatorfrcrange", "torque_limit_nm"]
    dof = robot.qvel_idx
    for sign in (1.0, -1.0):
        robot.reset(0)
        robot.step(Far(sign).act(None, None), 1)
        expected = sign * np.array([12.0, 12.0, 3.0])
        # the reported torque (what energy is computed from) ...
        np.testing.assert_allclose(robot.drive_torque_nm(), expected, rtol=1e-12)
        # ... is what MuJoCo applied to the joints in that step
        np.testing.assert_allclose(robot.data.qfrc_actuator[dof], expected, rtol=1e-12)


def test_without_the_tighter_sources_ctrlrange_times_gear_applies(tmp_path):
    robot = SimRobot.from_profile(toys.write_leg(tmp_path, "{mode: pd, kp: 1000, kd: 0}"))
    assert robot.torque_limits.high_nm.tolist() == [20.0, 30.0, 5.0]
    assert robot.torque_limits.high_nm_source == ["ctrlrange×gear"] * 3
    robot.step(Far().act(None, None), 1)
    np.testing.assert_allclose(robot.drive_torque_nm(), [20.0, 30.0, 5.0])
    np.testing.assert_allclose(robot.data.qfrc_actuator[robot.qvel_idx], [20.0, 30.0, 5.0])


def test_the_checker_says_which_limit_applies(tmp_path):
    profile = toys.write_leg(tmp_path, ACTUATION, xml=TIGHT_XML)
    robot = SimRobot.from_profile(profile)
    notes: list[str] = []
    assert check_controller(Far(), robot, notes=notes) == []
    assert ("torque limit hip: ±12 N·m from forcerange; looser: ctrlrange×gear -20..20, "
            "torque_limit_nm -50..50") in notes
    assert ("torque limit knee: ±12 N·m from actuatorfrcrange; looser: ctrlrange×gear -30..30, "
            "torque_limit_nm -50..50") in notes
    assert "torque limit ankle: ±3 N·m from torque_limit_nm; looser: ctrlrange×gear -5..5" in notes
    # `sawbench simulate --check` prints the same lines
    lines: list[str] = []
    assert check_targets([tmp_path / "p.yaml"], str(profile), "test_limits:Far", lines.append)
    assert lines[0] == f"robot {profile}, controller test_limits:Far: ok"
    assert "  torque limit knee: ±12 N·m from actuatorfrcrange; looser: ctrlrange×gear -30..30, " \
           "torque_limit_nm -50..50" in lines


ASYMMETRIC = """\
<mujoco>
  <worldbody>
    <body>
      <joint name="j" type="hinge" actuatorfrcrange="-6 7"/>
      <geom size="0.1" mass="1"/>
    </body>
    <body pos="1 0 0">
      <joint name="k" type="hinge"/>
      <geom size="0.1" mass="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="a" joint="j" gear="-10" ctrllimited="true" ctrlrange="-1 1" forcelimited="true" forcerange="-0.5 0.8"/>
    <motor name="free" joint="k" gear="2"/>
  </actuator>
</mujoco>
"""


def test_asymmetric_limits_and_a_negative_gear():
    # joint-side ranges of a: ctrlrange × gear [-10, 10], forcerange × gear [-8, 5], actuatorfrcrange
    # [-6, 7]: tightest [-6, 5], the low end from actuatorfrcrange, the high end from forcerange
    model = mujoco.MjModel.from_xml_string(ASYMMETRIC)
    lim = torque_limits(model, [0, 1])
    assert lim.low_nm.tolist() == pytest.approx([-6.0, -np.inf])
    assert lim.high_nm.tolist() == pytest.approx([5.0, np.inf])
    assert lim.low_nm_source == ["actuatorfrcrange", "none"]
    assert lim.high_nm_source == ["forcerange", "none"]
    assert lim.describe()[0].startswith("a (joint j): -6 N·m (from actuatorfrcrange) to 5 N·m (from forcerange)")
    assert lim.describe()[1] == "free (joint k): no limit"
    # the ctrl interval the drive clamps to gives exactly those torques in MuJoCo
    data = mujoco.MjData(model)
    for ctrl, torque in ((lim.ctrl_low[0], 5.0), (lim.ctrl_high[0], -6.0)):
        data.ctrl[0] = ctrl
        mujoco.mj_forward(model, data)
        assert data.qfrc_actuator[0] == pytest.approx(torque, rel=1e-12)


def test_the_profile_check_refuses_actuators_that_are_not_plain_motors(tmp_path):
    from sawbench.sim.checker import check_profile
    xml = toys.LEG_XML.replace('<motor name="knee" joint="knee" gear="20"',
                               '<position name="knee" joint="knee" kp="50" gear="20"')
    problems = check_profile(toys.write_leg(tmp_path, "{mode: pd, kp: 100, kd: 1}", xml=xml))
    assert problems == ["actuation: actuator 'knee' is not a plain <motor> (force = ctrl); the drives command "
                        "ctrl = torque / gear, so its torque and limits would be wrong"]
    assert check_profile(toys.write_leg(tmp_path / "plain", "{mode: pd, kp: 100, kd: 1}")) == []
