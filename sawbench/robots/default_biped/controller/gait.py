"""Gait timing, the phase state machine and swing-foot trajectories.

Phases:

- ``stand``: both feet on the ground, centre of mass over the middle of the soles.
- ``shift``: both feet down, the weight moves onto the stance foot before a step
  (walk start, or the short unloading shift of a push-recovery step).
- ``swing``: single support; the swing foot follows a trajectory whose landing
  point is re-planned from the DCM until 80 % of the swing. A touchdown ends it and
  the next swing starts at once (no double support), or, when a stand is commanded
  and the DCM rests between the feet, the robot returns to ``stand``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

STAND, SHIFT, SWING = "stand", "shift", "swing"

#: Single-support duration of a walking step (s).
STEP_S = 0.40
#: Duration of the first step of a push recovery (s).
RECOVERY_STEP_S = 0.30
#: Weight shift before the first walking step / before a recovery step (s).
WALK_SHIFT_S = 0.25
RECOVERY_SHIFT_S = 0.04
#: Swing apex height (m) and landing target below the ground (m, so the foot seeks contact).
SWING_HEIGHT_M = 0.07
LANDING_DEPTH_M = 0.002
#: Fractions of the swing between which the foot moves horizontally.
SWING_X_START = 0.02
SWING_X_END = 0.92
#: Fraction of the swing after which a loaded, low foot counts as landed.
EARLY_TOUCHDOWN = 0.95
#: Fraction of the swing after which the landing point is frozen.
REPLAN_UNTIL = 0.8


def other(side: str) -> str:
    """The other foot."""
    return "right" if side == "left" else "left"


def min_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk blend 0 -> 1 on s in [0, 1]: value, d/ds, d2/ds2."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    s2 = s * s
    return (10 * s2 * s - 15 * s2 * s2 + 6 * s2 * s2 * s,
            30 * s2 - 60 * s2 * s + 30 * s2 * s2,
            60 * s - 180 * s2 + 120 * s2 * s)


def bump(s: float) -> tuple[float, float, float]:
    """64 s^3 (1-s)^3 (peak 1 at s = 0.5): value, d/ds, d2/ds2."""
    if s <= 0.0 or s >= 1.0:
        return 0.0, 0.0, 0.0
    u = 1.0 - s
    val = 64 * s**3 * u**3
    d1 = 64 * (3 * s**2 * u**3 - 3 * s**3 * u**2)
    d2 = 64 * (6 * s * u**3 - 18 * s**2 * u**2 + 6 * s**3 * u)
    return val, d1, d2


@dataclass
class SwingTrajectory:
    """Reference of the swing sole: minimum-jerk horizontal motion, bump-shaped lift."""

    start_xy: np.ndarray
    start_z: float
    start_yaw: float
    duration_s: float
    target_xy: np.ndarray = field(default_factory=lambda: np.zeros(2))
    target_yaw: float = 0.0

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
        """Position, velocity, acceleration (3-vectors), yaw and yaw rate at time ``t`` in the swing."""
        T = self.duration_s
        s = t / T
        # horizontal motion between 5 % and 90 % of the swing: lift clear first, land flat
        t0, t1 = SWING_X_START, SWING_X_END
        sig = (s - t0) / (t1 - t0)
        h, dh, ddh = min_jerk(sig)
        span = (t1 - t0) * T
        # in Python floats (the same IEEE operations as on the 2-vectors, without NumPy's cost per call)
        (x0, y0), (x1, y1) = self.start_xy.tolist(), self.target_xy.tolist()
        dx, dy = x1 - x0, y1 - y0
        zb, dzb, ddzb = bump(s)
        zm, dzm, ddzm = min_jerk(s)
        z_end = -LANDING_DEPTH_M
        z = self.start_z + (z_end - self.start_z) * zm + SWING_HEIGHT_M * zb
        vz = ((z_end - self.start_z) * dzm + SWING_HEIGHT_M * dzb) / T
        az = ((z_end - self.start_z) * ddzm + SWING_HEIGHT_M * ddzb) / (T * T)
        if s > 1.0:
            # late: keep pressing down slowly until contact is found
            z, vz, az = z_end - 0.1 * (t - T), -0.1, 0.0
        pos = np.array([x0 + dx * h, y0 + dy * h, z])
        vel = np.array([dx * dh / span, dy * dh / span, vz])
        acc = np.array([dx * ddh / (span * span), dy * ddh / (span * span), az])
        dyaw = np.arctan2(np.sin(self.target_yaw - self.start_yaw), np.cos(self.target_yaw - self.start_yaw))
        yaw = self.start_yaw + dyaw * h
        yaw_rate = dyaw * dh / span
        return pos, vel, acc, yaw, yaw_rate


@dataclass
class GaitState:
    """Mutable state of the phase machine."""

    phase: str = STAND
    phase_start_s: float = 0.0
    swing_side: str = "left"
    step_s: float = STEP_S
    shift_s: float = WALK_SHIFT_S
    recovering: bool = False
    swing: SwingTrajectory | None = None
    step_start_com: np.ndarray = field(default_factory=lambda: np.zeros(2))
    step_start_s: float = 0.0
    dcm_end_target: np.ndarray | None = None
    step_count: int = 0
    speed_correction: np.ndarray = field(default_factory=lambda: np.zeros(2))
    last_step_vel: list = field(default_factory=list)

    @property
    def stance_side(self) -> str:
        """The supporting foot during a swing or shift."""
        return other(self.swing_side)


def touchdown(t_in_swing: float, duration_s: float, sole_z: float, normal_force_n: float, weight_n: float) -> bool:
    """Whether the swing foot has landed.

    A contact counts only when the sole is really low: declaring a touchdown on a toe
    scuff early in the swing hands the weight to a foot that is not under the body.
    """
    s = t_in_swing / duration_s
    if s > EARLY_TOUCHDOWN and normal_force_n > 0.2 * weight_n and sole_z < 0.02:
        return True
    return s >= 1.0 and sole_z < 0.004
