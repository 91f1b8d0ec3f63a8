# A small variant of protocols/velocity.yaml for the reward audit of docs/reward.md ("Reward audit"):
# fewer trials (and for pushes, two forces and one duration); the comments below are the original's.
# Velocity test: "Metric 4: Velocity Accuracy" of the paper.
schema_version: 2
test: velocity
name: velocity-audit
description: From standing, walk at 1 m/s forward for 10 s, then stand; distance travelled.

# "We test velocity command following accuracy by commanding 1 m/s for 10 seconds."
# x is the robot's facing direction, y its left.
velocity_x_m_s: 1.0
velocity_y_m_s: 0.0
duration_s: 6

# "The distance traveled is then manually measured and averaged across trials."
# The paper does not state the number of trials; we use 5.
trials: 2

# "... each trial of the experiments starts the duration clock when the robot is in a
#  standing position": the robot stands for settle_s after the stand command before the
# walk is commanded (the paper gives no time; we use 2 s).
settle_s: 2.0

# "... after Δt seconds the standing command is issued." We measure once the robot has
# stood for 3 s ("velocity ramp up and down are assumed symmetrical, thus canceling out").
settle_after_s: 3.0

sim:
  init_qpos_noise: 0.002
  push_onset_jitter_s: 0.0
  friction_range: [0.9, 1.1]
  mass_scale_range: [0.97, 1.03]
  delay_steps_range: [0, 0]
