"""The default biped's dimensions as its controller reads them from the MuJoCo model.

The controller takes what depends on the robot's build from the model it is reset on,
so that a variant of the robot (another profile over the same model with other masses,
``extends: default_biped`` in a robot profile, see docs/robots.md) or an edited model is
controlled with its own numbers: the masses and inertias through the whole-body dynamics
(:mod:`.wbc` works on the model itself), and these dimensions here. Values the model does
not give fall back to those of the shipped model.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco

#: The shipped model's values, used when the model lacks the element they are read from.
STAND_PELVIS_M = 0.96
STEP_WIDTH_M = 0.20
SOLE_HALF_M = (0.11, 0.05)


@dataclass(frozen=True)
class BipedGeometry:
    """``stand_pelvis_m``: pelvis height of the ``stand`` keyframe; ``step_width_m``: lateral
    distance between the hips (the nominal step width); ``sole_half_m``: half length and half
    width of the sole box."""

    stand_pelvis_m: float = STAND_PELVIS_M
    step_width_m: float = STEP_WIDTH_M
    sole_half_m: tuple[float, float] = SOLE_HALF_M

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> "BipedGeometry":
        """The dimensions of ``model`` (see the module docstring)."""
        def find(kind, name):
            return mujoco.mj_name2id(model, kind, name)

        stand = STAND_PELVIS_M
        key, pelvis = find(mujoco.mjtObj.mjOBJ_KEY, "stand"), find(mujoco.mjtObj.mjOBJ_BODY, "pelvis")
        if key >= 0 and pelvis >= 0 and model.body_jntnum[pelvis] > 0:
            j = model.body_jntadr[pelvis]
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                stand = float(model.key_qpos[key, model.jnt_qposadr[j] + 2])
        width = STEP_WIDTH_M
        left, right = find(mujoco.mjtObj.mjOBJ_BODY, "left_hip_roll_link"), find(mujoco.mjtObj.mjOBJ_BODY, "right_hip_roll_link")
        if left >= 0 and right >= 0:
            width = float(model.body_pos[left, 1] - model.body_pos[right, 1])
        sole = SOLE_HALF_M
        foot = find(mujoco.mjtObj.mjOBJ_GEOM, "left_foot")
        if foot >= 0 and model.geom_type[foot] == mujoco.mjtGeom.mjGEOM_BOX:
            sole = (float(model.geom_size[foot, 0]), float(model.geom_size[foot, 1]))
        return cls(stand, width, sole)
