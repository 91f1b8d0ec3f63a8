# Roadrunner pretrained Digit policy: clock.
# Constants transcribed from osudrl/roadrunner (MIT License): see NOTICE.md beside this file.
# LSTM policy trained with the linear-clock reward, 76 inputs; it steps in place when told to stand.
# Weights are read from SAWBENCH_DIGIT_DIR: an extracted copy (policies/clock/) or a
# roadrunner checkout (pretrained_models/...). With torch installed actor.pt is used,
# otherwise actor_weights.npz + actor_meta.json.
kind: roadrunner-lstm
description: LSTM policy trained with the linear-clock reward, 76 inputs; it steps in place when told to stand.
checkpoint:
  - ${SAWBENCH_DIGIT_DIR}/policies/clock
  - ${SAWBENCH_DIGIT_DIR}/pretrained_models/LocomotionClockEnv/digit-LocomotionClockEnv/11-06-18-09
backend: auto
rate_hz: 50
# setpoint = action + offset (roadrunner's digit.py offsets, rounded to 8 digits as there).
action_offset_rad: [0.33302015, -0.02661787, 0.19236959, 0.22897105, -0.01297343, -0.02038523, -0.10554271, 0.89485253, -0.00863756, 0.34478028, -0.33302007, 0.02661954, -0.19238219, -0.22897119, 0.01412999, 0.01937679, 0.1054447, -0.89489043, 0.00885979, -0.34472329]
passive_joints: ["left-leg/shin", "left-leg/tarsus", "left-leg/heel-spring", "left-leg/toe-pitch", "left-leg/toe-roll", "right-leg/shin", "right-leg/tarsus", "right-leg/heel-spring", "right-leg/toe-pitch", "right-leg/toe-roll"]
gyro_sensor: torso/base/imu-gyro
# Linear clock: cycle 0.7 s, swing ratio 0.5, period shifts [0, 0.5]; the phase starts at U(0, T).
clock: {cycle_time_s: 0.7, swing_ratios: [0.5, 0.5], period_shifts: [0.0, 0.5]}
