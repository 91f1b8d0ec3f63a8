# A small variant of protocols/push.yaml for the reward audit of docs/reward.md ("Reward audit"):
# fewer trials (and for pushes, two forces and one duration); the comments below are the original's.
# Push test: "Metric 1: Standing Fall Percentage" of the paper (van Marum et al.).
schema_version: 2
test: push
name: push-audit
description: Impulse pushes while standing, four directions, the paper's force and duration ranges.

# "We focus on disturbances in the positive and negative X and Y directions, where the
#  positive X direction is the direction faced by the robot."
directions: ["+x", "-x", "+y", "-y"]

# "The range for force and duration is [79, 214] N and [200, 500] ms."
# The paper gives only these ranges, not its grid. This grid is our choice: six forces
# spanning the range (79 N and 214 N are its ends) and four durations in 100 ms steps.
# A force may be written as `mass_kg: 8.06` instead; the sheet then says which weight to
# hang and the force is m·g with g = 9.80665 m/s².
forces:
  - force_n: 100
  - force_n: 180
durations_ms: [300]

# "For each impulse, we attempt 5 trials to gauge reliability ..."
trials_per_condition: 1
# "... and stop testing at the first failure to avoid damage to the robot."
stop_rule: first_failure
# Impulses are tested from the weakest to the strongest in each direction, so that a
# failure happens before the riskier pushes (our reading of the paper's procedure).
order: ascending_impulse

# "The rope is always attached to Digit at the same height of 122 cm."
rope_height_m: 1.22

# "... additional disturbance tests of 258 N @ 500 ms, the max our pulling device is
#  capable of." A condition above this impulse (in N·s) is refused as unsafe.
max_impulse_ns: 130

# "Each trial involves initializing the robot by issuing a standing command and then using
#  the device ... to provide the specified impulse weight and duration." The paper gives
# no times; we stand 3 s before the push (settle_s: the same field, with the same meaning,
# in every protocol, on hardware and in simulation), and a fall within 5 s after it counts.
settle_s: 3.0
recovery_window_s: 5.0

# Variation between simulated repeats (ignored on hardware), so repeats are not copies.
sim:
  init_qpos_noise: 0.002
  push_onset_jitter_s: 0.2
  friction_range: [0.9, 1.1]
  mass_scale_range: [0.97, 1.03]
  delay_steps_range: [0, 0]
