"""The per-step state the reward reads, and the robot-specific targets it compares with.

Every array of a :class:`RewardState` has the same *leading axes* (written ``...``): none
for one robot at one step, ``(T,)`` for a trace over time, ``(N,)`` for ``N`` robots at one
step (a vector environment), ``(T, N)`` for both. The trailing axes are fixed per field
(table in docs/reward.md). Frames: "heading frame" is the world frame turned by the base's
yaw, so x points where the robot faces and z is up.

History-dependent quantities (time since single contact, air time at touchdown, the
previous action, the base acceleration) are fields of the state: a trace computes them
with :mod:`sawbench.reward.history`, a stepping environment carries them with
:class:`sawbench.reward.history.ContactTracker`. The terms are then pure functions of
one state.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np

from ..errors import ValidationError

#: Trailing shape of each field (``None``: any one length, the same for that field's uses).
TRAILING: dict[str, tuple] = {
    "command": (3,), "base_vel_xy": (2,), "base_quat": (4,), "heading_target": (),
    "base_height": (), "base_acc": (3,), "time_since_single_contact": (),
    "feet_touchdown": (2,), "feet_air_time": (2,), "feet_rpy": (2, 3), "feet_pos": (2, 3),
    "arm_qpos": (None,), "action": (None,), "prev_action": (None,), "motor_torque": (None,),
    "base_ang_vel": (3,), "feet_force": (2,), "feet_lin_vel": (2, 3), "feet_ang_vel": (2, 3), "clock_phase": (),
}
#: Fields only some terms read (the periodic clock reward's); left out, they are zeros.
OPTIONAL = ("base_ang_vel", "feet_force", "feet_lin_vel", "feet_ang_vel", "clock_phase")


@dataclass(frozen=True)
class RewardState:
    """Everything Table I reads at one control step (or many: see the module docstring).

    Units: m, s, rad, N·m. Quaternions ``(w, x, y, z)``, body to world.
    """

    #: ``(..., 3)`` user command ``[c_x, c_y, c_yaw]`` (m/s, m/s, rad/s); standing is ``[0, 0, 0]``.
    command: np.ndarray
    #: ``(..., 2)`` base linear velocity in the heading frame (m/s).
    base_vel_xy: np.ndarray
    #: ``(..., 4)`` base orientation.
    base_quat: np.ndarray
    #: ``(...)`` commanded heading (rad): the yaw command integrated (:func:`~sawbench.reward.history.heading_target`).
    heading_target: np.ndarray
    #: ``(...)`` base height above the ground (m).
    base_height: np.ndarray
    #: ``(..., 3)`` base linear acceleration in the world frame, gravity not included (m/s²).
    base_acc: np.ndarray
    #: ``(...)`` seconds since exactly one foot was last in contact (0 now, ``inf`` never).
    time_since_single_contact: np.ndarray
    #: ``(..., 2)`` left, right: the foot touched down at this step (in contact now, not at the previous step).
    feet_touchdown: np.ndarray
    #: ``(..., 2)`` seconds the foot had been in the air before this touchdown (read only where ``feet_touchdown``).
    feet_air_time: np.ndarray
    #: ``(..., 2, 3)`` roll, pitch, yaw of each foot in the heading frame (rad).
    feet_rpy: np.ndarray
    #: ``(..., 2, 3)`` position of each foot relative to the base, in the heading frame (m).
    feet_pos: np.ndarray
    #: ``(..., A)`` arm joint positions (rad); ``A`` may be 0 for a robot without arms.
    arm_qpos: np.ndarray
    #: ``(..., J)`` action of this step (PD setpoints, rad).
    action: np.ndarray
    #: ``(..., J)`` action of the previous step (equal to ``action`` at an episode's first step).
    prev_action: np.ndarray
    #: ``(..., M)`` motor torques (N·m).
    motor_torque: np.ndarray
    #: ``(..., 3)`` base angular velocity, world frame (rad/s). Optional (zeros when not given).
    base_ang_vel: np.ndarray | None = None
    #: ``(..., 2)`` magnitude of each foot's ground reaction force (N). Optional.
    feet_force: np.ndarray | None = None
    #: ``(..., 2, 3)`` linear velocity of each foot, world frame (m/s). Optional.
    feet_lin_vel: np.ndarray | None = None
    #: ``(..., 2, 3)`` angular velocity of each foot, world frame (rad/s). Optional.
    feet_ang_vel: np.ndarray | None = None
    #: ``(...)`` phase of the gait clock in cycles, ``[0, 1)`` (the clock reward's). Optional.
    clock_phase: np.ndarray | None = None

    def __post_init__(self):
        lead = np.asarray(self.command).shape[:-1]
        for name in OPTIONAL:
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.zeros(lead + TRAILING[name]))
        lead = None
        for f in fields(self):
            dtype = bool if f.name == "feet_touchdown" else float
            value = np.asarray(getattr(self, f.name), dtype=dtype)
            object.__setattr__(self, f.name, value)
            trailing = TRAILING[f.name]
            if value.ndim < len(trailing):
                raise ValueError(f"RewardState.{f.name}: expected trailing shape {_shape(trailing)}, got {value.shape}")
            here = value.shape[: value.ndim - len(trailing)]
            tail = value.shape[value.ndim - len(trailing):]
            if any(want is not None and want != got for want, got in zip(trailing, tail)):
                raise ValueError(f"RewardState.{f.name}: expected trailing shape {_shape(trailing)}, got {value.shape}")
            if lead is None:
                lead = here
            elif here != lead:
                raise ValueError(f"RewardState.{f.name}: leading axes {here} differ from command's {lead}")
        if self.action.shape != self.prev_action.shape:
            raise ValueError(f"RewardState.prev_action: shape {self.prev_action.shape} differs from action's {self.action.shape}")

    @property
    def lead_shape(self) -> tuple:
        """The leading axes shared by every field."""
        return self.command.shape[:-1]

    def at(self, index: Any) -> "RewardState":
        """The state at ``index`` of the leading axes (``state.at(5)``, ``state.at((5, 2))``)."""
        return RewardState(**{f.name: getattr(self, f.name)[index] for f in fields(self)})


def _shape(trailing: tuple) -> str:
    return "(..., " + ", ".join("any" if t is None else str(t) for t in trailing) + ")" if trailing else "(...)"


@dataclass(frozen=True)
class RewardTargets:
    """Robot-specific targets of Table I (``c_h``, ``c_feet``, ``c_arm``, ``t_max``).

    The paper names them but gives no values: they belong to the robot (typically its
    standing pose). Arrays are converted and shape-checked on construction.
    """

    #: ``c_h``: base height (m).
    base_height_m: float
    #: ``t_max``: per-motor torque limit (N·m), ``(M,)`` or one value for all.
    torque_max_nm: np.ndarray
    #: ``c_feet``: feet positions relative to the base in the heading frame, ``(2, 3)`` (m).
    feet_pos_m: np.ndarray
    #: ``c_feet,rpy``: feet roll, pitch, yaw in the heading frame, ``(2, 3)`` (rad).
    feet_rpy_rad: np.ndarray = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    #: ``c_arm``: arm joint positions, ``(A,)`` (rad).
    arm_qpos_rad: np.ndarray = ()
    #: ``c_rp``: base roll and pitch (rad); upright by default.
    base_roll_pitch_rad: np.ndarray = (0.0, 0.0)
    #: The setpoints of a zero action, ``(J,)`` (rad; the clock reward's action penalty is
    #: against them). Empty: zeros.
    default_action_rad: np.ndarray = ()
    #: Action / motor indices of the hip roll and hip yaw joints (the clock reward's hip terms).
    hip_index: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "base_height_m", float(self.base_height_m))
        object.__setattr__(self, "hip_index", tuple(int(i) for i in self.hip_index))
        for name, shape in (("torque_max_nm", None), ("feet_pos_m", (2, 3)), ("feet_rpy_rad", (2, 3)),
                            ("arm_qpos_rad", None), ("base_roll_pitch_rad", (2,)), ("default_action_rad", None)):
            value = np.asarray(getattr(self, name), dtype=float)
            if shape is not None and value.shape != shape:
                raise ValueError(f"RewardTargets.{name}: expected shape {shape}, got {value.shape}")
            if shape is None and value.ndim > 1:
                raise ValueError(f"RewardTargets.{name}: expected a list of numbers, got shape {value.shape}")
            object.__setattr__(self, name, value)
        if np.any(self.torque_max_nm <= 0) or self.torque_max_nm.size == 0:
            raise ValueError("RewardTargets.torque_max_nm: torque limits must be given and positive")


def targets_from_profile(profile: Mapping, name: str = "robot profile") -> RewardTargets:
    """Read :class:`RewardTargets` from the ``reward_targets`` mapping of a parsed robot profile.

    ``profile`` is the profile as a plain mapping (for example the data of
    :func:`sawbench.yamlio.load_yaml`); its ``reward_targets`` section holds the fields of
    :class:`RewardTargets` (required: ``base_height_m``, ``torque_max_nm``, ``feet_pos_m``;
    optional: ``feet_rpy_rad``, ``arm_qpos_rad``, ``base_roll_pitch_rad``). A mapping that is itself
    that section is accepted too. Problems raise :class:`ValidationError` naming ``name``
    and the field.
    """
    section = profile.get("reward_targets", profile) if isinstance(profile, Mapping) else None
    if not isinstance(section, Mapping):
        raise ValidationError(f"{name}: reward_targets: expected a mapping of reward targets")
    known = {f.name for f in fields(RewardTargets)}
    problems = [f"{name}: reward_targets.{k}: unknown field (valid: {', '.join(sorted(known))})"
                for k in section if k not in known]
    problems += [f"{name}: reward_targets.{k}: required field is missing"
                 for k in ("base_height_m", "torque_max_nm", "feet_pos_m") if k not in section]
    if problems:
        raise ValidationError(f"{name}: invalid reward targets ({len(problems)} problem(s))", problems)
    try:
        return RewardTargets(**dict(section))
    except (ValueError, TypeError) as exc:
        raise ValidationError(f"{name}: reward_targets: {exc}") from None
