# yaml-language-server: $schema=../sawbench-protocol.schema.json
# Push test with an adaptive boundary search (simulation only): "Metric 1: Standing Fall
# Percentage" of the paper (van Marum et al.), with the fixed grid replaced, per direction and
# duration, by a QUEST+ search for the force at which survival crosses 50 % (docs/search.md).
# On hardware `sawbench plan` plans the grid below as push.yaml does; the search applies to
# simulation.
schema_version: 2
test: push
name: push-search
description: Impulse pushes while standing, four directions, the paper's ranges; the boundary found by adaptive search in simulation.

# "We focus on disturbances in the positive and negative X and Y directions, where the
#  positive X direction is the direction faced by the robot."
directions: ["+x", "-x", "+y", "-y"]

# "The range for force and duration is [79, 214] N and [200, 500] ms."
# The paper gives only these ranges, not its grid. This grid is our choice: six forces
# spanning the range (79 N and 214 N are its ends) and four durations in 100 ms steps.
# A force may be written as `mass_kg: 8.06` instead; the sheet then says which weight to
# hang and the force is m·g with g = 9.80665 m/s².
forces:
  - force_n: 79
  - force_n: 100
  - force_n: 120
  - force_n: 150
  - force_n: 180
  - force_n: 214
durations_ms: [200, 300, 400, 500]

# "For each impulse, we attempt 5 trials to gauge reliability ..."
# (the grid: 6 forces x 5 trials = 30 trials per direction x duration, used on hardware)
trials_per_condition: 5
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

# The adaptive search (simulation only). Per direction x duration it pushes with forces in
# [79, 214] N (the range above; the safety limit caps it at 130 N·s / duration, which the
# paper's ranges never reach: 214 N x 500 ms = 107 N·s) and places each push where its
# outcome is expected to tell most about the boundary.
search:
  # QUEST+ (Watson 2017, the `questplus` package): the next force minimises the expected
  # entropy of the posterior over (F50, spread) after the push.
  method: quest_plus
  # At most 7 pushes per direction x duration: under a quarter of the grid's 30 (7/30 = 23 %): the saving a search is for.
  budget: 7
  # The width rule may stop a search only after 4 pushes: with fewer, a posterior can look
  # narrow because the spread of the boundary is still unknown.
  min_trials: 4
  # Stop early when the 95 % credible interval of J50 is narrower than 4 N·s: finer than the
  # grid's two lowest impulses at 200 ms (79 N and 100 N: 15.8 and 20.0 N·s). With 7 pushes
  # the budget usually ends the search first (docs/search.md has the numbers).
  stop_width_ns: 4.0
  # One push in 50 may end against the boundary (a slip, an unlucky onset): the success
  # probability runs from 0.98 for weak pushes to 0.02 for strong ones.
  lapse: 0.02
  # The forces the search may choose: 79, 81, ..., 213 and 214 N.
  force_step_n: 2.0
  # Report the impulses survived with probability 0.5 and 0.9 (J50, J90), as the grid's
  # logistic fit does.
  targets: [0.5, 0.9]
