# Trained by: sawbench train default-biped --recipe sc --steps 150000 --seed 0 --envs 8
# policy.onnx is read relative to this file; docs/train.md describes it.
kind: policy
description: RecurrentPPO policy trained by sawbench train on default-biped with recipe sc (150528 steps, seed 0)
version: sawbench 0.1.0 train step 150528 seed 0
policy: policy.onnx
format: onnx
decimation: 20
joints:
- left_hip_roll
- left_hip_yaw
- left_hip_pitch
- left_knee
- left_ankle_pitch
- left_ankle_roll
- right_hip_roll
- right_hip_yaw
- right_hip_pitch
- right_knee
- right_ankle_pitch
- right_ankle_roll
default_pose_rad:
- 0.0
- 0.0
- -0.291294
- 0.604931
- -0.313637
- 0.0
- 0.0
- 0.0
- -0.291294
- 0.604931
- -0.313637
- 0.0
gains:
  kp:
  - 300.0
  - 160.0
  - 400.0
  - 500.0
  - 240.0
  - 120.0
  - 300.0
  - 160.0
  - 400.0
  - 500.0
  - 240.0
  - 120.0
  kd:
  - 15.0
  - 8.0
  - 20.0
  - 25.0
  - 12.0
  - 6.0
  - 15.0
  - 8.0
  - 20.0
  - 25.0
  - 12.0
  - 6.0
action:
  scale: 0.5
  clip: 1.0
observation:
- term: projected_gravity
  source: base
- term: base_ang_vel
  source: base
- term: command
- term: joint_pos
- term: joint_vel
  scale: 0.1
- term: last_action
observation_clip: 100.0
recurrent:
  reset: hidden_state
  hidden_state:
  - input: h_in
    output: h_out
    shape:
    - 2
    - 1
    - 64
  - input: c_in
    output: c_out
    shape:
    - 2
    - 1
    - 64
