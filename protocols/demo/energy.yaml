# yaml-language-server: $schema=../../sawbench-protocol.schema.json
# The demo's energy test: measured on the velocity walk, as in the paper ("During the same
# 10 second walk we record positive work done by the motors").
schema_version: 2
test: energy
name: energy
description: Positive motor work per metre on the demo walk.
velocity_x_m_s: 1.0
velocity_y_m_s: 0.0
duration_s: 10
trials: 7
settle_s: 1.0
settle_after_s: 2.0
share_velocity_walk: true
work_definition: positive_per_joint
sim:
  init_qpos_noise: 0.002
  push_onset_jitter_s: 0.0
  friction_range: [0.9, 1.1]
  mass_scale_range: [0.97, 1.03]
  delay_steps_range: [0, 0]
