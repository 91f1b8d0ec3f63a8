# yaml-language-server: $schema=../../sawbench-protocol.schema.json
# The demo's push test: the paper's procedure (see ../push.yaml for the sentences each field
# comes from) on a reduced grid, so the demo campaign runs in a few minutes on two cores.
schema_version: 2
test: push
name: push
description: Demo push grid, four directions, three forces, two durations, two trials each.
directions: ["+x", "-x", "+y", "-y"]
forces:
  - force_n: 79
  - force_n: 120
  - force_n: 180
durations_ms: [200, 400]
trials_per_condition: 2
stop_rule: first_failure
order: ascending_impulse
rope_height_m: 1.22
max_impulse_ns: 130
settle_s: 1.5
recovery_window_s: 3.0
sim:
  init_qpos_noise: 0.002
  push_onset_jitter_s: 0.2
  friction_range: [0.9, 1.1]
  mass_scale_range: [0.97, 1.03]
  delay_steps_range: [0, 0]
