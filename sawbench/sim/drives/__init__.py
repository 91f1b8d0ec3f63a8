"""Drive laws: how a controller's targets become actuator commands at every physics step.

Two laws, chosen by the robot profile's ``actuation.mode``:

- :class:`TorqueDrive`: targets are joint-side torques (N·m), limited and delayed.
- :class:`PDDrive`: targets are joint position setpoints (rad);
  τ = kp·(setpoint − q) − kd·q̇, limited and delayed. With ``kd_as_joint_damping`` the
  kd term is left to MuJoCo's implicit joint damping (roadrunner's scheme, which is
  numerically more stable at large kd); ``speed_torque_limit`` adds roadrunner's
  positive-side motor speed-torque curve.

Both clamp their command to the limits of :mod:`sawbench.sim.limits`: the tightest of
the MJCF's ``actuatorfrcrange``, ``forcerange`` and ``ctrlrange`` × gear and the profile's
``torque_limit_nm``, so that what they report is what MuJoCo applies.

Both report the full joint-side torque the drive applied in the last physics step
(:attr:`Drive.torque_nm`), including the damper when it is implemented as joint
damping, because that is what a real drive applies and what the energy metric needs.

The law runs in Python once per physics step, so it is written for speed: the
constants are computed once, the operations write into preallocated buffers, and
:meth:`Drive.advance` (the loop :class:`~sawbench.sim.robot.SimRobot` uses) reads the
MuJoCo state through views bound once and works out the torques of a whole controller
period in one vectorised pass after stepping. With a delay line of ``d`` steps the command
applied at a step was computed ``d`` steps earlier, so the law runs once per ``d`` steps on
the states recorded meanwhile (a ``(d, n)`` block: the same operations element by element,
hence the same numbers) instead of once per step. The law takes arrays with leading
dimensions too (a block of steps, or a batch of trials). :meth:`Drive.ctrl` is the same
law, one step at a time, for callers that hold their own state.
"""
from .base import Drive, _selector, rpm_to_rad_s  # noqa: F401 (_selector: for the tests)
from .pd import PDDrive
from .torque import TorqueDrive

__all__ = ["Drive", "PDDrive", "TorqueDrive", "rpm_to_rad_s"]
