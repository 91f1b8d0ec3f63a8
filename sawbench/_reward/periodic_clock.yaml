# The periodic clock reward of the paper's baseline controller: van Marum et al. compare
# their Single Contact policy with a "Clock Based RL" controller "trained using a
# state-of-the-art clock-based [allgaitsclocks] reward function" ("clock based rewards and
# inputs"), and note that "the clock framework incentivizes low foot velocities in standing
# mode". The paper prints no formula. The published clock policy (its experiment.info:
# "reward_name: locomotion_linear_clock_reward", "clock_type: linear") was trained with the
# authors' code in the osudrl/roadrunner repository:
# env/rewards/locomotion_linear_clock_reward/locomotion_linear_clock_reward.py (the terms)
# and reward_weight.json beside it (the "weighting" and "scaling" of each term below).
# Every term is e^{-scaling * cost}; docs/reward.md ("The periodic clock baseline") gives each.
schema_version: 1
kind: reward
name: periodic_clock
description: The clock-based baseline of the paper, as the authors' code trains it (linear periodic clock).
terms:
  # "x_vel" / "y_vel": weighting 0.1, scaling 2.0; |v - c| per axis in the world frame, the
  # command turned by the commanded heading; "deadzones around the speed reward": below 0.05 it is 0.
  clock_x_velocity: {weight: 0.1, scale: 2.0, deadzone_mps: 0.05}
  clock_y_velocity: {weight: 0.1, scale: 2.0, deadzone_mps: 0.05}
  # "base_orientation": 0.1, 30; quaternion_distance (1 - <q1, q2>^2) against upright at the
  # commanded heading, "Deadzone around quaternion as well": below 5e-3 it is 0.
  clock_orientation: {weight: 0.1, scale: 30.0, deadzone: 0.005}
  # "l_foot_cost_forcevel" / "r_foot_cost_forcevel": 0.1, 1.0; force/75 weighted by the swing
  # clock (linear_clock(percent_transition = 0.2)), foot speed by the stance clock (1 - it).
  clock_left_foot_force_velocity: {weight: 0.1, scale: 1.0, force_scale_n: 75.0, transition: 0.2}
  clock_right_foot_force_velocity: {weight: 0.1, scale: 1.0, force_scale_n: 75.0, transition: 0.2}
  # "l_foot_cost_pos" / "r_foot_cost_pos": 0.1, 40; (des_foot_height - foot height)^2 weighted
  # by linear_clock(percent_transition = 0.7); des_foot_height 0.1 m up to 1 m/s, 0.3 m at 3 m/s.
  clock_left_foot_height: {weight: 0.1, scale: 40.0, transition: 0.7, height_m: 0.1, max_height_m: 0.3}
  clock_right_foot_height: {weight: 0.1, scale: 40.0, transition: 0.7, height_m: 0.1, max_height_m: 0.3}
  # "l_foot_orientation" / "r_foot_orientation": 0.025, 20; each foot against flat at the commanded heading.
  clock_left_foot_orientation: {weight: 0.025, scale: 20.0}
  clock_right_foot_orientation: {weight: 0.025, scale: 20.0}
  # "action_penalty": 0.1, 1.0; "Only penalize hip roll/yaw": sum of |action| of those joints.
  clock_hip_action: {weight: 0.1, scale: 1.0}
  # "ctrl_penalty": 0.05, 8.0; sum(|last_action - action|) / len(action).
  clock_action_difference: {weight: 0.05, scale: 8.0}
  # "trq_penalty": 0.05, 0.075; sum(|torque| of hip roll/yaw) / 4.
  clock_hip_torque: {weight: 0.05, scale: 0.075}
  # "base_transacc": 0.025, 1.0; norm of the base's x, y acceleration.
  clock_base_acceleration: {weight: 0.025, scale: 1.0}
  # "base_rotvel": 0.025, 2.0; np.linalg.norm(base_vel[3:]) of the 3-element linear velocity
  # is 0, so the published code earns this term's full weight at every step (as_published).
  clock_base_rotation: {weight: 0.025, scale: 2.0, as_published: true}
