schema_version: 1
campaign_id: golden000002
created_at: '2026-01-16T09:00:00+00:00'
sawbench_version: 0.1.0
seed: 11
robot: digit
operator: golden
controllers:
- a
- b
protocols:
- name: push
  hash: sha256:4d155b32157641ee
  resolved:
    schema_version: 2
    test: push
    name: push
    description: Two directions, three forces, 200 ms, three repeats, the paper's
      first-failure stop rule.
    directions:
    - +x
    - -y
    forces:
    - force_n: 79.0
      mass_kg: null
    - force_n: 150.0
      mass_kg: null
    - force_n: 214.0
      mass_kg: null
    durations_ms:
    - 200.0
    trials_per_condition: 3
    stop_rule: first_failure
    order: ascending_impulse
    rope_height_m: 1.22
    max_impulse_ns: 130.0
    settle_s: 3.0
    recovery_window_s: 5.0
    sim:
      init_qpos_noise: 0.002
      push_onset_jitter_s: 0.2
      friction_range:
      - 0.9
      - 1.1
      mass_scale_range:
      - 0.97
      - 1.03
      delay_steps_range:
      - 0
      - 0
- name: rotation
  hash: sha256:c78c86b3a398d380
  resolved:
    schema_version: 2
    test: rotation
    name: rotation
    description: 0.5 rad/s for 1 and 5 s, two repeats.
    omega_rad_s: 0.5
    durations_s:
    - 1.0
    - 5.0
    circle_diameter_m: 0.6096
    trials: 2
    settle_s: 2.0
    settle_after_s: 3.0
    sim:
      init_qpos_noise: 0.002
      push_onset_jitter_s: 0.2
      friction_range:
      - 0.9
      - 1.1
      mass_scale_range:
      - 0.97
      - 1.03
      delay_steps_range:
      - 0
      - 0
- name: velocity
  hash: sha256:926140b334d697d2
  resolved:
    velocity_x_m_s: 1.0
    velocity_y_m_s: 0.0
    duration_s: 10.0
    trials: 3
    settle_s: 2.0
    settle_after_s: 3.0
    schema_version: 2
    test: velocity
    name: velocity
    description: 1 m/s for 10 s, three repeats.
    sim:
      init_qpos_noise: 0.002
      push_onset_jitter_s: 0.2
      friction_range:
      - 0.9
      - 1.1
      mass_scale_range:
      - 0.97
      - 1.03
      delay_steps_range:
      - 0
      - 0
- name: energy
  hash: sha256:a43406c43fbe3d3f
  resolved:
    velocity_x_m_s: 1.0
    velocity_y_m_s: 0.0
    duration_s: 10.0
    trials: 3
    settle_s: 2.0
    settle_after_s: 3.0
    schema_version: 2
    test: energy
    name: energy
    description: Positive work per metre, measured on the velocity walks.
    work_definition: positive_per_joint
    required_channels:
    - time_s
    - '*.torque_nm'
    - '*.velocity_rad_s'
    share_velocity_walk: true
    sim:
      init_qpos_noise: 0.002
      push_onset_jitter_s: 0.2
      friction_range:
      - 0.9
      - 1.1
      mass_scale_range:
      - 0.97
      - 1.03
      delay_steps_range:
      - 0
      - 0
