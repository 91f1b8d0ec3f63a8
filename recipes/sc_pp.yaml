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
# With dynamics randomization the authors' env/tasks/locomotionenv/locomotionenv.py `step`
# adds np.random.randint(0, 6) Hz to the 50 Hz policy rate at every step (50-55 Hz).
control: {dt_s: 0.02, pd_dt_s: 0.0005, rate_jitter_hz: [0, 5]}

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
  # locomotionenv.py `randomize_commands`: "Clip to avoid useless commands": a component
  # drawn within 0.1 of zero (m/s, m/s, rad/s) is set to 0.
  dead_zone: {x_mps: 0.1, y_mps: 0.1, yaw_radps: 0.1}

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

# "Our domain randomization is similar to [Duan et al. 2023]." The paper lists no ranges.
# These are the authors' own, from their published training code (the osudrl/roadrunner
# repository; docs/train.md cites each file and value): env/robots/digit/dynamics_randomization.json
# as applied by sim/generic_sim.py `randomize_dynamics` and env/genericenv.py `reset_simulation`.
domain_randomization:
  per_body: true                      # "mass", "ipos", "damping": one draw per body / joint
  friction_range: [0.8, 1.2]          # "friction": [-0.2, 0.2], floor friction x (1 + U)
  mass_scale_range: [0.75, 1.25]      # "mass": [-0.25, 0.25], each body's mass x (1 + U)
  damping_scale_range: [0.5, 3.5]     # "damping": [-0.5, 2.5], each joint's damping x (1 + U)
  com_offset_m: 0.05                  # "ipos": [-0.05, 0.05] m added to each body's centre of mass
  torque_delay_s: [0.002, 0.0035]     # "torque-delay": [4, 8] -> np.random.randint(4, 8): 4-7 cycles of 0.5 ms
  motor_strength_range: [0.9, 1.0]    # "torque-efficiency": [0.9, 1.0], the motor torque x U
  floor_tilt_rad: 0.05                # "slope": [-0.05, 0.05] rad, the floor's roll and pitch
  contact_stiffness_scale_range: [0.9, 1.1]   # "solref": [-0.1, 0.1] of the feet geoms' time constant
  spring_scale_range: [0.9, 1.1]      # "spring": [-0.1, 0.1] of the joint springs (Digit's shin, heel)
  encoder_offset_rad: 0.05            # "encoder-noise": [-0.05, 0.05] rad per joint, for the episode

# experiment.info of both published policies: "state_noise: [0.05, 0.1, 0.01, 0.1, 0.01, 0.1]",
# the standard deviations env/genericenv.py `get_robot_state` adds at every step to the base
# orientation (a rotation by three angles), its angular velocity, the motor positions and
# velocities and the joint positions and velocities.
observation_noise:
  orientation_rad: 0.05
  angular_velocity_radps: 0.1
  joint_position_rad: 0.01
  joint_velocity_radps: 0.1

# "Each episode begins with the robot initialized in a default standing position": the pose,
# at a heading drawn by env/genericenv.py `randomize_base_orientation` (np.random.uniform(-pi, pi)).
initial_state:
  heading_rad: [-3.141593, 3.141593]
  joint_position_noise_rad: 0.0

# The authors sized the per-body mass and centre-of-mass draws for Digit, whose 47.9 kg are spread
# over 37 bodies (the heaviest 15 kg). Drawn per body, they move Digit's whole body by a standard
# deviation of 5.4 % of its mass and 1.08 cm of its centre of mass; the default biped carries 27 of
# its 47.2 kg in one body, so the same draws would move it by 8.6 % and 1.73 cm. Its own ranges
# move it as much as Digit's (python benchmarks/bench_train.py --mass-spread; docs/train.md).
robots:
  default_biped:
    reason: >-
      per-body mass and centre-of-mass draws scaled by 0.627 (Digit's mass concentration 0.375
      over the biped's 0.598), so that they move the biped's whole-body mass and centre of mass
      as much as the authors' ranges move Digit's
    domain_randomization:
      mass_scale_range: [0.843, 1.157]
      com_offset_m: 0.031
