"""The left-right mirror of the training spec's observation and action (for the mirror loss).

The paper trains "with a mirror loss, to encourage symmetry in policy behavior": the policy's
action for the mirrored observation, mirrored back, should equal its action. Mirroring is
the reflection in the robot's sagittal plane (the base's x-z plane). For each actuated
joint, its counterpart is the joint of the same name with left and right swapped
(``left``/``right``, ``Left``/``Right``, ``l_``/``r_``), and the sign follows from the two
joints' axes in the standing pose: a rotation about axis ``a`` mirrors to a rotation about
``−M·a`` (``M = diag(1, −1, 1)``), so the sign is ``−(a_counterpart · M·a)`` (roll and yaw
joints flip, pitch joints keep theirs, for the usual axes). The base terms: the projected
gravity (a polar vector) mirrors by ``M``, the angular velocity (an axial vector) by ``−M``,
in the frame they are read in (a sensor's frame is turned into the base's and back); the
command's ``c_y`` and ``c_yaw`` change sign; the clock's inputs swap their left and right
entries, and its phase moves by half a cycle (sine and cosine change sign).

:func:`mirror_maps` returns ``(obs_index, obs_sign, action_index, action_sign)``: mirrored
``x[k] = sign[k] · x[index[k]]``.
"""
from __future__ import annotations

import mujoco
import numpy as np

from ..errors import ValidationError

_M = np.diag([1.0, -1.0, 1.0])
_SWAPS = (("left", "right"), ("Left", "Right"), ("LEFT", "RIGHT"), ("l_", "r_"), ("L_", "R_"))


def counterpart(name: str) -> str:
    """``name`` with its side swapped (the name itself when it names no side)."""
    for a, b in _SWAPS:
        if a in name:
            return name.replace(a, b)
        if b in name:
            return name.replace(b, a)
    return name


def joint_mirror(robot) -> tuple[np.ndarray, np.ndarray]:
    """``(index, sign)`` over the robot's actuated joints (actuator order)."""
    m, d = robot.model, robot.data
    names = robot.joint_names()
    robot.reset(0, noise=False)
    axes = []
    for j in robot.joint_ids:
        if int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise ValidationError(f"robot {robot.profile.name!r}: the mirror needs hinge or slide joints")
        axes.append(d.xaxis[j].copy())
    index, sign = np.zeros(len(names), dtype=int), np.zeros(len(names))
    for k, name in enumerate(names):
        other = counterpart(name)
        if other not in names:
            raise ValidationError(f"robot {robot.profile.name!r}: joint {name!r} has no mirror joint {other!r}")
        o = names.index(other)
        index[k] = o
        polar = int(m.jnt_type[robot.joint_ids[k]]) == int(mujoco.mjtJoint.mjJNT_SLIDE)
        dot = float(axes[o] @ (_M @ axes[k]))
        sign[k] = np.sign(dot) if polar else -np.sign(dot)
    return index, sign


def _frame_mirror(robot, source: str, axial: bool) -> np.ndarray:
    """The 3×3 mirror of a vector read in ``source``'s frame (``base`` or ``sensor:<name>``)."""
    mirror = -_M if axial else _M
    if not source.startswith("sensor:"):
        return mirror
    m, d = robot.model, robot.data
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, source[7:])
    obj = int(m.sensor_objid[sid])
    if int(m.sensor_objtype[sid]) == int(mujoco.mjtObj.mjOBJ_SITE):
        frame = d.site_xmat[obj].reshape(3, 3)
    else:
        frame = d.xmat[obj].reshape(3, 3)
    base = d.xmat[robot.base_id].reshape(3, 3)
    r = base.T @ frame              # sensor coordinates → base coordinates
    return r.T @ mirror @ r


def mirror_maps(robot, spec: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(obs_index, obs_sign, action_index, action_sign)`` of the training ``spec`` on ``robot``."""
    j_index, j_sign = joint_mirror(robot)
    n = len(j_index)
    obs_index, obs_sign, start = [], [], 0
    for term in spec["observation"]:
        kind = term["term"]
        if kind in ("projected_gravity", "base_ang_vel"):
            mat = _frame_mirror(robot, term.get("source", "base"), axial=kind == "base_ang_vel")
            perm = np.argmax(np.abs(mat), axis=1)
            if not np.allclose(np.abs(mat[np.arange(3), perm]), 1.0, atol=1e-6):
                raise ValidationError(f"robot {robot.profile.name!r}: the frame of {kind} is not aligned with the "
                                      "base's axes; its mirror is no signed permutation")
            obs_index += [start + int(p) for p in perm]
            obs_sign += [float(np.sign(mat[i, perm[i]])) for i in range(3)]
            size = 3
        elif kind == "command":
            obs_index += [start, start + 1, start + 2]
            obs_sign += [1.0, -1.0, -1.0]
            size = 3
        elif kind in ("joint_pos", "joint_vel", "last_action"):
            obs_index += [start + int(i) for i in j_index]
            obs_sign += list(j_sign)
            size = n
        elif kind == "constant":
            size = len(term["values"])
            obs_index += [start + size - 1 - i for i in range(size)] if size == 2 else [start + i for i in range(size)]
            obs_sign += [1.0] * size
        elif kind == "gait_phase":
            size = len(term.get("functions", ["sin", "cos"]))
            obs_index += [start + i for i in range(size)]
            obs_sign += [-1.0] * size
        else:
            raise ValidationError(f"no mirror for the observation term {kind!r}")
        start += size
    return np.array(obs_index), np.array(obs_sign), j_index, j_sign
