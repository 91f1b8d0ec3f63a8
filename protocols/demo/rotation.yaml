# yaml-language-server: $schema=../../sawbench-protocol.schema.json
# The demo's rotation test: 0.5 rad/s as in the paper, for 1 and 5 s (the paper also has 30 s).
schema_version: 2
test: rotation
name: rotation
description: Demo rotation, 0.5 rad/s for 1 and 5 s, three trials each.
omega_rad_s: 0.5
durations_s: [1, 5]
circle_diameter_m: 0.6096
trials: 3
settle_s: 1.0
settle_after_s: 2.0
sim:
  init_qpos_noise: 0.002
  push_onset_jitter_s: 0.0
  friction_range: [0.9, 1.1]
  mass_scale_range: [0.97, 1.03]
  delay_steps_range: [0, 0]
