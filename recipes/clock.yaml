# Training recipe of the paper's baseline, the "Clock Based RL" controller of van Marum et
# al., "Revisiting Reward Design and Evaluation for Robust Humanoid Standing and Walking":
# "trained using a state-of-the-art clock-based [allgaitsclocks] reward function", with
# "clock based rewards and inputs". The paper describes its training no further; the
# published clock policy was trained by the authors' code (osudrl/roadrunner,
# env/tasks/locomotionclockenv/locomotionclockenv.py, LocomotionClockEnv) with the
# settings of its experiment.info, which this recipe follows. docs/reward.md describes the fields.
schema_version: 1
kind: recipe
name: clock
description: The periodic clock baseline (clock inputs and the clock reward), as the authors trained it.

# experiment.info: "reward_name: locomotion_linear_clock_reward" (sawbench/_reward/periodic_clock.yaml)
reward: periodic_clock

# experiment.info: "policy_rate: 50"; locomotionclockenv.py `step` adds
# np.random.randint(0, 6) Hz with dynamics randomization, as the Single Contact recipes.
control: {dt_s: 0.02, pd_dt_s: 0.0005, rate_jitter_hz: [0, 5]}

# experiment.info: "traj_len: 300" (6 s at 50 Hz); the reward module's compute_done ends an
# episode when "self.reward < 0.4" (and at a fall).
episode: {duration_s: 6.0, end_on_fall: true, min_reward: 0.4}

# locomotionclockenv.py: "_x_velocity_bounds = [-0.5, 2.0]", "_y_velocity_bounds = [-0.3, 0.3]",
# "_turn_rate_bounds = [-0.4, 0.4]", "_randomize_commands_bounds = [50, 250]" (np.random.randint:
# 50-249 steps), modes ['in-place-stand', 'in-place-turn', 'walk', 'walk-sideways', 'walk-turn']
# drawn with p=[0.2, 0.2, 0.3, 0.1, 0.2] ("walk" keeps x and y and no turn: category planar).
commands:
  window_steps: [50, 249]
  categories: [standing, rotating_in_place, planar, lateral, omnidirectional]
  category_weights: [0.2, 0.2, 0.3, 0.1, 0.2]
  x_mps: [-0.5, 2.0]
  y_mps: [-0.3, 0.3]
  yaw_radps: [-0.4, 0.4]
  dead_zone: {x_mps: 0.1, y_mps: 0.1, yaw_radps: 0.1}

# LocomotionClockEnv applies no random pushes.
pushes: {probability_per_step: 0.0, force_n: [0, 0], duration_s: [0.02, 0.02], direction: horizontal}

# experiment.info: "clock_type: linear", "full_clock: False", "full_gait: False", so
# locomotionclockenv.py fixes "_swing_ratio_bounds = [0.5, 0.5]", "_period_shift_bounds = [0.0, 0.0]"
# (shifts [0, 0.5]) and "_cycle_time_bounds = [0.7, 0.7]"; env/util/periodicclock.py starts
# each episode at "np.random.uniform(0, self._cycle_time)". The policy reads the swing ratios,
# the period shifts and the sine and cosine of the phase.
clock: {cycle_time_s: 0.7, swing_ratio: 0.5, period_shifts: [0.0, 0.5], random_phase: true}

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
