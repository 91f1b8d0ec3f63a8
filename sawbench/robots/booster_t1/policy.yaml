# Booster T1 walking policy (booster_gym deploy/models/T1.pt, TorchScript) as a generic
# Values transcribed from BoosterRobotics/booster_gym (Apache-2.0): see NOTICE.md beside this file.
# policy spec: observation layout, scales and gait clock from booster_gym's envs/T1.yaml
# (training) and deploy/configs/T1.yaml. 47 inputs, 12 outputs, 50 Hz.
kind: policy
description: booster_gym T1 walking policy (MLP, 47 inputs, gait clock).
policy:
  - ${SAWBENCH_T1_DIR}/policy/T1.pt
  - ${SAWBENCH_T1_DIR}/deploy/models/T1.pt
format: torchscript
# 10 physics steps of 2 ms per action.
decimation: 10
joints: [Left_Hip_Pitch, Left_Hip_Roll, Left_Hip_Yaw, Left_Knee_Pitch, Left_Ankle_Pitch, Left_Ankle_Roll,
         Right_Hip_Pitch, Right_Hip_Roll, Right_Hip_Yaw, Right_Knee_Pitch, Right_Ankle_Pitch, Right_Ankle_Roll]
default_pose_rad: [-0.2, 0.0, 0.0, 0.4, -0.25, 0.0, -0.2, 0.0, 0.0, 0.4, -0.25, 0.0]
gains:
  kp: [200, 200, 200, 200, 50, 50, 200, 200, 200, 200, 50, 50]
  kd: [5, 5, 5, 5, 1, 1, 5, 5, 5, 5, 1, 1]
action: {scale: 1.0, clip: 1.0}
# Trained with gait frequencies in [1, 2] Hz; on the stand command the frequency is 0:
# the clock stops and the clock and command inputs are zero.
gait: {frequency_hz: 1.5, stop_when_standing: true}
observation:
  - {term: projected_gravity, source: "sensor:orientation", scale: 1.0}
  - {term: base_ang_vel, source: "sensor:angular-velocity", scale: 1.0}
  - {term: command, scale: [1.0, 1.0, 1.0]}
  - {term: gait_phase, functions: [cos, sin]}
  - {term: joint_pos, scale: 1.0}
  - {term: joint_vel, scale: 0.1}
  - {term: last_action}
