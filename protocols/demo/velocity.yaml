# yaml-language-server: $schema=../../sawbench-protocol.schema.json
# The demo's velocity test: the paper's 1 m/s for 10 s, seven trials.
schema_version: 2
test: velocity
name: velocity
description: Demo walk, 1 m/s forward for 10 s, seven trials.
velocity_x_m_s: 1.0
velocity_y_m_s: 0.0
duration_s: 10
trials: 7
settle_s: 1.0
settle_after_s: 2.0
sim:
  init_qpos_noise: 0.002
  push_onset_jitter_s: 0.0
  friction_range: [0.9, 1.1]
  mass_scale_range: [0.97, 1.03]
  delay_steps_range: [0, 0]
