# The single-contact reward of van Marum et al., "Revisiting Reward Design and Evaluation
# for Robust Humanoid Standing and Walking", Table I ("Reward Terms"): every term with the
# paper's weight and the constants of its definition. Copy this file to write a variant;
# docs/reward.md describes each field. "The resulting reward function is composed of a
# number of additively weighted reward terms, which are shown in Table I along with the
# associated weights."
schema_version: 1
kind: reward
name: single_contact
description: Table I of the paper, the reward of the Single Contact and Single Contact++ policies.
terms:
  # "x, y velocity: e^{-5·(v_xy − c_xy)} if c_s, e^{-5·(v_xy − c_xy)²} else; 0.15, 0.15".
  # The standing branch is printed without square or absolute value; we read it as
  # e^{-5·|v − c|} (standing_form: abs). `literal` computes it as printed.
  x_velocity: {weight: 0.15, scale: 5.0, standing_form: abs}
  y_velocity: {weight: 0.15, scale: 5.0, standing_form: abs}
  # "Yaw orient.: e^{-300·qd(q_yaw, c_yaw)}; 0.1", "qd(·) = quaternion distance function".
  # We read qd as 1 − <q1, q2>² (one_minus_dot_squared); `angle` uses the rotation angle.
  yaw_orientation: {weight: 0.1, scale: 300.0, distance: one_minus_dot_squared}
  # "Roll, pitch orient.: e^{-30·qd(q_rp, c_rp)}; 0.2"
  roll_pitch_orientation: {weight: 0.2, scale: 30.0, distance: one_minus_dot_squared}
  # "Feet contact: 1 if c_s; 1 if n_c,t* = 1 for any t* in [t − 0.2, t]; 0 else; 0.1"
  feet_contact: {weight: 0.1, grace_s: 0.2}
  # "Base height: e^{-20·|p_z − c_h|}; 0.05"
  base_height: {weight: 0.05, scale: 20.0}
  # "Feet airtime: 1 if c_s; Σ_{f∈(l,r)} (t_air,f − 0.4)·1_td,f else; 1.0†"
  # "† note that the feet airtime reward is the only sparse reward, therefore the weight is
  #  significantly higher than other terms."
  feet_airtime: {weight: 1.0, offset_s: 0.4}
  # "Feet orientation: e^{-Σ|r_feet,rp − c_feet,rp|} if |c_yaw| > 0, e^{-Σ|r_feet,rpy − c_feet,rpy|} else; 0.05"
  feet_orientation: {weight: 0.05, scale: 1.0}
  # "Feet position: e^{-3·|p_feet − c_feet|} if c_s, 1 else; 0.05"; "loosely define the foot
  # position during stance": we compare the horizontal offsets (axes: xy).
  feet_position: {weight: 0.05, scale: 3.0, axes: xy}
  # "Arm: e^{-3·||θ_arm − c_arm||}; 0.03"
  arm: {weight: 0.03, scale: 3.0}
  # "Base acceleration: e^{-0.01·Σ|b_xyz|}; 0.1"
  base_acceleration: {weight: 0.1, scale: 0.01}
  # "Action difference: e^{-0.02·Σ|a_t − a_{t−1}|}; 0.02"
  action_difference: {weight: 0.02, scale: 0.02}
  # "Torque: e^{-0.02·(1/N)·Σ|t_motor|/t_max}; 0.02"
  torque: {weight: 0.02, scale: 0.02}
