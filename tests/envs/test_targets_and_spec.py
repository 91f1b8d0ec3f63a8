"""Reward targets from the profile and the standing pose; the per-robot training spec."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sawbench
from sawbench.envs.targets import robot_targets
from sawbench.envs.training_spec import base_sources, decimation, pd_gains, training_spec
from sawbench.errors import ValidationError
from sawbench.reward import shipped_recipe
from sawbench.sim.robot import SimRobot

BIPED = Path(sawbench.__file__).parent / "robots" / "default_biped"
LIMITS = [150, 80, 200, 250, 120, 60] * 2          # ctrlrange of biped.xml, N·m


def biped_profile(tmp_path, extra: str = "") -> Path:
    """The default biped's profile with ``extra`` appended, its model by absolute path."""
    text = (BIPED / "profile.yaml").read_text(encoding="utf-8")
    text = text.replace("mjcf: biped.xml", f"mjcf: {BIPED / 'biped.xml'}")
    path = tmp_path / "biped.yaml"
    path.write_text(text + extra, encoding="utf-8")
    return path


def test_biped_targets_come_from_the_standing_keyframe():
    t = robot_targets(SimRobot.from_profile("default-biped"))
    tg = t.targets
    assert tg.base_height_m == pytest.approx(0.96)                 # the keyframe's pelvis height
    np.testing.assert_allclose(tg.torque_max_nm, LIMITS)
    # hip, knee and ankle pitch of the keyframe add up to 0: the soles are level
    assert -0.291294 + 0.604931 - 0.313637 == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(tg.feet_rpy_rad, 0.0, atol=1e-6)
    left, right = tg.feet_pos_m
    assert left[1] == pytest.approx(-right[1]) and left[1] > 0      # mirrored, left foot on the left
    assert left[0] == pytest.approx(right[0]) and left[2] == pytest.approx(right[2]) and left[2] < -0.8
    assert tg.arm_qpos_rad.shape == (0,) and t.arm_qpos_idx.shape == (0,)


def test_profile_targets_override_the_defaults(tmp_path):
    path = biped_profile(tmp_path, "reward_targets:\n  base_height_m: 0.9\n  torque_max_nm: 100\n"
                                   "  arm_joints: [left_hip_yaw, right_hip_yaw]\n")
    robot = SimRobot.from_profile(path)
    t = robot_targets(robot)
    assert t.targets.base_height_m == 0.9
    np.testing.assert_array_equal(t.targets.torque_max_nm, 100.0)
    np.testing.assert_array_equal(t.targets.arm_qpos_rad, [0.0, 0.0])     # hip yaw 0 in the keyframe
    m = robot.model
    assert list(t.arm_qpos_idx) == [m.jnt_qposadr[m.joint(n).id] for n in ("left_hip_yaw", "right_hip_yaw")]


def test_bad_targets_name_the_field(tmp_path):
    with pytest.raises(ValidationError, match="reward_targets.arm_joints.*'elbow'"):
        robot_targets(SimRobot.from_profile(biped_profile(tmp_path, "reward_targets: {arm_joints: [elbow]}\n")))
    with pytest.raises(ValidationError, match=r"biped.yaml:\d+: reward_targets: arm_qpos_rad has 2 values for 1"):
        SimRobot.from_profile(biped_profile(tmp_path, "reward_targets: {arm_joints: [left_knee], arm_qpos_rad: [1, 2]}\n"))
    with pytest.raises(ValidationError, match=r"biped.yaml:\d+: reward_targets.height: unknown field"):
        SimRobot.from_profile(biped_profile(tmp_path, "reward_targets: {height: 1}\n"))


def test_biped_training_spec_by_hand():
    robot = SimRobot.from_profile("default-biped")
    spec = training_spec(robot, shipped_recipe("sc"))
    assert spec["joints"] == [f"{s}_{j}" for s in ("left", "right")
                              for j in ("hip_roll", "hip_yaw", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")]
    assert spec["default_pose_rad"] == pytest.approx([0, 0, -0.291294, 0.604931, -0.313637, 0] * 2)
    kp, kd = pd_gains(robot)
    assert kp == pytest.approx([x / 0.5 for x in LIMITS]) and kd == pytest.approx([x / 10 for x in LIMITS])
    assert decimation(robot, shipped_recipe("sc")) == 20              # 20 ms over 1 ms
    assert base_sources(robot) == {"projected_gravity": "base", "base_ang_vel": "base"}
    assert [t["term"] for t in spec["observation"]] == ["projected_gravity", "base_ang_vel", "command",
                                                        "joint_pos", "joint_vel", "last_action"]


def test_a_control_period_that_is_no_whole_number_of_physics_steps_is_refused(tmp_path):
    recipe = shipped_recipe("sc").model_copy(update={"control": shipped_recipe("sc").control.model_copy(
        update={"dt_s": 0.0205})})
    with pytest.raises(ValidationError, match="0.0205"):
        decimation(SimRobot.from_profile("default-biped"), recipe)


def test_the_policy_adapter_takes_a_torque_driven_robot_only_with_gains(tmp_path):
    from sawbench.sim.adapters.policy_spec import controller_from_spec
    robot = SimRobot.from_profile("default-biped")
    spec = training_spec(robot, shipped_recipe("sc"))
    del spec["gains"]
    spec["policy"] = "p.onnx"
    with pytest.raises(ValidationError, match="must give the PD gains"):
        controller_from_spec(spec, tmp_path / "c.yaml", None, robot)


def test_a_torque_driven_robot_runs_the_pd_law_with_its_limits_and_delay():
    robot = SimRobot.from_profile("default-biped")
    kp, kd = np.full(12, 1000.0), np.full(12, 10.0)
    robot.use_pd_drive(kp, kd)
    q0 = robot.joint_position_rad()
    setpoints = q0 + np.linspace(-0.3, 0.3, 12)
    robot.step(setpoints, 1)
    # at rest: τ = kp·(s − q0), clipped to the ctrlrange limits
    np.testing.assert_allclose(robot.drive.torque_nm, np.clip(1000 * (setpoints - q0), -np.array(LIMITS), LIMITS))
    # moving: τ = kp·(s − q) − kd·q̇ from the state before the step
    q, qd = robot.data.qpos[robot.qpos_idx].copy(), robot.data.qvel[robot.qvel_idx].copy()
    assert np.any(qd != 0)
    robot.step(setpoints, 1)
    np.testing.assert_allclose(robot.drive.torque_nm, np.clip(1000 * (setpoints - q) - 10 * qd,
                                                              -np.array(LIMITS), LIMITS), rtol=1e-12)
    robot.set_variation(None)                  # the delay line and limits survive a new variation
    assert robot.drive.delay_steps == 0 and type(robot.drive).__name__ == "PDDrive"


def test_a_base_without_free_joint_or_sensors_has_no_observation_source(tmp_path):
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim"))
    import toy_robots
    robot = SimRobot.from_profile(toy_robots.write_glider(tmp_path))   # slides and a hinge, no sensors
    with pytest.raises(ValidationError, match="no free joint and no orientation .framequat. or gyro sensor"):
        base_sources(robot)
