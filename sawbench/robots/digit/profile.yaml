# Agility Robotics Digit V3 in MuJoCo, driven as osudrl/roadrunner drives it at evaluation.
# Constants transcribed from osudrl/roadrunner (MIT License): see NOTICE.md beside this file.
#
# The model is not part of sawbench: set SAWBENCH_DIGIT_DIR to a folder that holds it,
# either a roadrunner checkout (sim/digit_sim/digit-v3.xml) or an extracted copy
# (model/digit-v3.xml). See docs/robots.md.
schema_version: 1
name: digit
description: Digit V3 (47.9 kg), mesh collision model, PD drives with roadrunner's delay and speed-torque limit.
model:
  mjcf:
    - ${SAWBENCH_DIGIT_DIR}/model/digit-v3.xml
    - ${SAWBENCH_DIGIT_DIR}/sim/digit_sim/digit-v3.xml
  # roadrunner sets opt.disableflags = 0 at reset, which turns midphase back on.
  clear_disable_flags: true
  floor_geom: floor
base_body: torso/base
feet:
  - {name: left, bodies: [left-leg/toe-roll]}
  - {name: right, bodies: [right-leg/toe-roll]}
# The paper ties the rope to the robot 1.22 m above the ground.
rope: {body: torso/base, height_m: 1.22}
actuation:
  mode: pd
  # All 20 motors in MuJoCo order (= the policies' action order).
  kp: [80.0, 80.0, 110.0, 140.0, 40.0, 40.0, 80.0, 80.0, 50.0, 80.0, 80.0, 80.0, 110.0, 140.0, 40.0, 40.0, 80.0, 80.0, 50.0, 80.0]
  kd: [8.0, 8.0, 10.0, 12.0, 6.0, 6.0, 9.0, 9.0, 7.0, 9.0, 8.0, 8.0, 10.0, 12.0, 6.0, 6.0, 9.0, 9.0, 7.0, 9.0]
  # Roadrunner: kd is the joint's (implicit) damping, the ctrl carries only kp·(setpoint − q);
  # commands reach the motors 6 physics steps (3 ms) late; the positive side of each
  # motor command is limited by a speed-torque curve from the actuator's `user` RPM.
  kd_as_joint_damping: true
  delay_steps: 6
  speed_torque_limit: true
standing_pose:
  # Roadrunner's reset pose (61 values; the leg rods' ball joints must match the closed chains).
  qpos: [0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.333020155, -0.026617873, 0.192369587, 0.993409734, -0.00104126145, 0.00182534311, 0.114597921, 0.228971047, 0.00148527831, -0.231455693, 0.000455857916, -0.0129734322, 0.989327705, 0.145524756, 0.00173630859, 0.00708678995, -0.0203852305, 0.988035432, 0.153876629, 6.5976956e-05, 0.0103905844, -0.00352778547, -0.0554992074, -0.105542715, 0.894852532, -0.00863756398, 0.34478028, -0.33302007, 0.026619536, -0.19238219, 0.993409659, 0.00104481446, 0.00182489637, -0.114598546, -0.228971188, -0.00148636971, 0.231454977, -0.000453425792, 0.014129994, 0.989323654, -0.14552155, 0.00180177609, -0.00767726135, 0.0193767895, 0.988041418, -0.153872399, 1.26073837e-05, -0.0098711779, 0.0023687421, 0.0555559678, 0.105444698, -0.894890429, 0.00885979401, -0.344723293]
fall:
  # The clock policy steps in place with the torso at about 0.74 m: not a fall.
  base_height_min_m: 0.6
  tilt_max_deg: 45
  non_foot_contact: true
# trials a worker advances together, one policy call for all of them per tick (docs/simulate.md)
batch: 16
controllers:
  single-contact: single-contact.yaml
  clock: clock.yaml
default_controller: single-contact
# Targets of the training reward (sawbench.envs, docs/gym.md): the arm term holds the four
# arm joints of each side at their reset angles; the other targets come from the reset pose.
reward_targets:
  arm_joints: [left-arm/shoulder-roll, left-arm/shoulder-pitch, left-arm/shoulder-yaw, left-arm/elbow,
               right-arm/shoulder-roll, right-arm/shoulder-pitch, right-arm/shoulder-yaw, right-arm/elbow]
