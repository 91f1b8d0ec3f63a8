# Booster T1 (legs only, 31.6 kg) in MuJoCo, as booster_gym's MuJoCo model describes it.
# Values transcribed from BoosterRobotics/booster_gym (Apache-2.0): see NOTICE.md beside this file.
#
# The model is not part of sawbench: set SAWBENCH_T1_DIR to a folder holding
# model/T1_locomotion.xml (an extracted copy) or resources/T1/T1_locomotion.xml (a
# booster_gym checkout). See docs/robots.md.
schema_version: 1
name: booster_t1
description: Booster T1 humanoid, 12 leg motors, explicit PD drives at 500 Hz, box feet.
model:
  mjcf:
    - ${SAWBENCH_T1_DIR}/model/T1_locomotion.xml
    - ${SAWBENCH_T1_DIR}/resources/T1/T1_locomotion.xml
  floor_geom: ground
base_body: Trunk
feet:
  # Sole outline from the foot's box geom.
  - {name: left, bodies: [left_foot_link]}
  - {name: right, bodies: [right_foot_link]}
# The T1 is 1.2 m tall: the rope is tied to the trunk at chest height.
rope: {body: Trunk, height_m: 0.85}
actuation:
  mode: pd
  # Training gains (booster_gym envs/T1.yaml: hip and knee 200/5, ankle 50/1), model order.
  kp: [200, 200, 200, 200, 50, 50, 200, 200, 200, 200, 50, 50]
  kd: [5, 5, 5, 5, 1, 1, 5, 5, 5, 5, 1, 1]
  # Torque limits are the actuators' ctrlrange.
standing_pose:
  base_position_m: [0.0, 0.0, 0.72]
  joint_positions_rad:
    Left_Hip_Pitch: -0.2
    Left_Knee_Pitch: 0.4
    Left_Ankle_Pitch: -0.25
    Right_Hip_Pitch: -0.2
    Right_Knee_Pitch: 0.4
    Right_Ankle_Pitch: -0.25
fall:
  # booster_gym ends training episodes below 0.45 m.
  base_height_min_m: 0.45
  tilt_max_deg: 45
  non_foot_contact: true
# trials a worker advances together, one policy call for all of them per tick (docs/simulate.md)
batch: 16
controllers:
  walk: policy.yaml
default_controller: walk
