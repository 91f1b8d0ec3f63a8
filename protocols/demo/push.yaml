# yaml-language-server: $schema=../../sawbench-protocol.schema.json
# The demo's push test: the paper's procedure (see ../push.yaml for the sentences each field
# comes from) on a reduced grid, so the demo campaign runs in about two minutes on two cores.
# Forward and backward only, where the demo's two controllers differ (their sideways response
# is the same), with three trials at each of nine impulses from 15.8 to 48 N·s around both
# controllers' J50s, so the verdict can tell them apart after Holm's adjustment.
schema_version: 2
test: push
name: push
description: Demo push grid, forward and backward, three forces, three durations, three trials each.
directions: ["+x", "-x"]
forces:
  - force_n: 79
  - force_n: 100
  - force_n: 120
durations_ms: [200, 300, 400]
trials_per_condition: 3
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
