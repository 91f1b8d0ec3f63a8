# A small variant of protocols/rotation.yaml for the reward audit of docs/reward.md ("Reward audit"):
# fewer trials (and for pushes, two forces and one duration); the comments below are the original's.
# Rotation test: "Metrics 2 and 3: In-Place Rotation Accuracy" of the paper.
schema_version: 2
test: rotation
name: rotation-audit
description: Rotate in place at 0.5 rad/s for 1, 5 and 30 s; angular error and lateral drift.

# "We measured the drift and heading accuracy for all controllers rotating at 0.5 rad/s
#  for 1, 5 and 30 seconds." Counter-clockwise (seen from above) is positive.
omega_rad_s: 0.5
durations_s: [5]

# "... the robot starts in a standing position in the middle of a 2ft diameter circle,
#  which is considered the region of zero positional error."  2 ft = 0.6096 m.
circle_diameter_m: 0.6096

# "... the robot starts in a standing position": the robot stands for settle_s after the
# stand command before the yaw rate is commanded (the paper gives no time; we use 2 s).
settle_s: 2.0

# "Error bars are standard deviation." The paper does not state the number of trials;
# we use 5, as for the pushes.
trials: 2

# "... lateral drift, which is measured as the distance of the furthest foot from the
#  boundary of the starting circle" at "the end of the trial": after the stand command we
# wait 3 s for the robot to come to rest before measuring.
settle_after_s: 3.0

sim:
  init_qpos_noise: 0.002
  push_onset_jitter_s: 0.0
  friction_range: [0.9, 1.1]
  mass_scale_range: [0.97, 1.03]
  delay_steps_range: [0, 0]
