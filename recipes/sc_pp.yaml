# Training recipe of the Single Contact++ policy of van Marum et al., "Revisiting Reward
# Design and Evaluation for Robust Humanoid Standing and Walking" (section "Benchmark Guided
# Improvement"): Single Contact's recipe with the disturbances and command windows changed.
# Each field quotes the sentence it comes from; docs/reward.md describes them.
schema_version: 1
kind: recipe
name: sc_pp
description: Single Contact++, pushes closer to the benchmark's and longer command windows.

# "We trained a new version of Single Contact RL, called Single Contact++ RL, by using the
#  same reward function but adjusting the simulated disturbances to be closer to the test
#  distribution."
reward: single_contact

# "The SaW controller is operated at 50Hz with the PD controllers operating at 2kHz."
control: {dt_s: 0.02, pd_dt_s: 0.0005}

# "Each episode begins with the robot initialized in a default standing position and lasts
#  for 16 seconds of simulated time, or is terminated early when the robot falls."
episode: {duration_s: 16.0, end_on_fall: true}

commands:
  # "... we increased the duration of commands before a new commands is sampled from
  #  [40, 100] timesteps to [100, 300] timesteps." At 50 Hz: 2-6 s, the training section's
  # "a new user command is uniformly sampled every 2 to 6 seconds".
  window_steps: [100, 300]
  # "... from five categories: [standing, walking in sagittal plane, walking laterally,
  #  rotating in place, omnidirectional walking]"
  categories: [standing, sagittal, lateral, rotating_in_place, omnidirectional]
  # "User command ranges are sampled from c_x: [-0.5, 2.0] m/s, c_y: [-0.5, 0.5] m/s,
  #  c_yaw: [-0.5, 0.5] rad/s."
  x_mps: [-0.5, 2.0]
  y_mps: [-0.5, 0.5]
  yaw_radps: [-0.5, 0.5]

pushes:
  # "... for each frame there is a 1% chance of getting a random push ..." (Single
  # Contact++ changed the pushes' size and length, not how often they come; a new push
  # does not start while one is under way.)
  probability_per_step: 0.01
  # "Specifically, the random pushes are uniformly sampled from [20N, 200N] and [200ms,
  #  500ms] uniformly in all three dimensions."
  force_n: [20, 200]
  duration_s: [0.2, 0.5]
  # "... uniformly in all three dimensions": a direction uniform over the sphere.
  direction: sphere

# "Our domain randomization is similar to [Duan et al. 2023]." The paper lists no ranges;
# ours, the same as in sc.yaml.
domain_randomization:
  friction_range: [0.7, 1.3]
  mass_scale_range: [0.9, 1.1]
  damping_scale_range: [0.5, 1.5]
  com_offset_m: 0.02
  delay_steps_range: [0, 2]
