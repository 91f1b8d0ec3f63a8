# Training recipe of the Single Contact policy of van Marum et al., "Revisiting Reward Design
# and Evaluation for Robust Humanoid Standing and Walking" (section "SaW Training and Reward
# Design"). Each field quotes the sentence it comes from; docs/reward.md describes them.
schema_version: 1
kind: recipe
name: sc
description: Single Contact, the paper's first training distribution (one-step pushes, short command windows).

# "... trained using our minimally-constrained SaW reward function from Table I"
reward: single_contact

# "The SaW controller is operated at 50Hz with the PD controllers operating at 2kHz."
control: {dt_s: 0.02, pd_dt_s: 0.0005}

# "Each episode begins with the robot initialized in a default standing position and lasts
#  for 16 seconds of simulated time, or is terminated early when the robot falls."
episode: {duration_s: 16.0, end_on_fall: true}

commands:
  # "... we increased the duration of commands before a new commands is sampled from
  #  [40, 100] timesteps to [100, 300] timesteps." Single Contact used [40, 100]
  # (0.8-2 s at 50 Hz). The training section's "a new user command is uniformly sampled
  # every 2 to 6 seconds" is [100, 300] timesteps at 50 Hz, the Single Contact++ window;
  # the two sentences disagree for Single Contact and we follow the explicit timesteps.
  window_steps: [40, 100]
  # "... from five categories: [standing, walking in sagittal plane, walking laterally,
  #  rotating in place, omnidirectional walking]". Drawn uniformly; a category sets the
  # components it does not use to 0 (standing is [0, 0, 0]).
  categories: [standing, sagittal, lateral, rotating_in_place, omnidirectional]
  # "User command ranges are sampled from c_x: [-0.5, 2.0] m/s, c_y: [-0.5, 0.5] m/s,
  #  c_yaw: [-0.5, 0.5] rad/s."
  x_mps: [-0.5, 2.0]
  y_mps: [-0.5, 0.5]
  yaw_radps: [-0.5, 0.5]

pushes:
  # "... for each frame there is a 1% chance of getting a random push ..."
  probability_per_step: 0.01
  # "These random pushes were uniformly sampled from a range of 200N to 800N, lasting a
  #  single timestep (20ms)."
  force_n: [200, 800]
  duration_s: [0.02, 0.02]
  # The direction is not stated. Single Contact++ moved to pushes "in all three
  # dimensions", so we read Single Contact's as horizontal (uniform in the ground plane).
  direction: horizontal

# "Our domain randomization is similar to [Duan et al. 2023]." The paper lists no ranges;
# these are our choice, moderate ranges of the kind used for Digit sim-to-real training.
# Single Contact++ changed only the disturbances and the command windows, so both recipes
# share them.
domain_randomization:
  friction_range: [0.7, 1.3]
  mass_scale_range: [0.9, 1.1]
  damping_scale_range: [0.5, 1.5]
  com_offset_m: 0.02
  delay_steps_range: [0, 2]
