# yaml-language-server: $schema=../sawbench-protocol.schema.json
# Energy test: "Metric 5: Energy Efficiency" of the paper.
schema_version: 2
test: energy
name: energy
description: Positive motor work per metre during the 1 m/s x 10 s walk.

# "During the same 10 second walk we record positive work done by the motors": the walk
# is the velocity test's. With share_velocity_walk, a campaign that also plans the
# velocity protocol measures energy on the velocity trials (one walk, two metrics).
# settle_s: standing time before the walk command, as in ../velocity.yaml.
velocity_x_m_s: 1.0
velocity_y_m_s: 0.0
duration_s: 10
trials: 5
settle_s: 2.0
settle_after_s: 3.0
share_velocity_walk: true

# "W = ∫ τ_t · ω_t dt, where τ_t represents the motor torques at time t with the motor
#  angular velocities ω_t." We count positive work per joint, Σ_j max(τ_j·ω_j, 0)
# ("we record positive work done by the motors"); `net` and `absolute` are alternatives.
# "This metric ignores motor losses, particularly significant when standing, so we omit
#  standing measurements": only the walking window is integrated.
work_definition: positive_per_joint

# "... we estimate the work done over a time interval by using the robot's estimated
#  torques": a log needs a time column and, per motor, torque and velocity.
required_channels: ["time_s", "*.torque_nm", "*.velocity_rad_s"]

sim:
  init_qpos_noise: 0.002
  push_onset_jitter_s: 0.0
  friction_range: [0.9, 1.1]
  mass_scale_range: [0.97, 1.03]
  delay_steps_range: [0, 0]
