"""What a simulated robot's state says: the base, the feet, contacts, falls, the drives.

:class:`RobotReadout` is the read-only half of :class:`~sawbench.sim.robot.SimRobot`
(which inherits it): the measurements the procedures, the fall criteria and the trial's
trace take from MuJoCo's data, by the indices the robot resolved from its profile.
"""
from __future__ import annotations

import math
from typing import Optional

import mujoco
import numpy as np

from ..errors import ValidationError

_OBJ = mujoco.mjtObj


def sole_points(m: mujoco.MjModel, foot, bodies, geoms, robot_name: str) -> tuple[int, np.ndarray]:
    """(body id, points in that body's frame) outlining ``foot``: its ``sole_points_m``, else the
    corners of the boxes bounding its (colliding) geoms."""
    if foot.sole_points_m is not None:
        return bodies[0], np.asarray(foot.sole_points_m, dtype=float)
    ids = list(geoms) + [g for b in bodies for g in np.flatnonzero(m.geom_bodyid == b)]
    colliding = [g for g in ids if m.geom_contype[g] or m.geom_conaffinity[g]]
    ids = colliding or ids
    if not ids:
        raise ValidationError(f"robot {robot_name!r}: foot {foot.name!r} has no geoms; give sole_points_m")
    body = int(m.geom_bodyid[ids[0]])
    pts = []
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    for g in ids:
        if m.geom_bodyid[g] != body:
            continue
        centre, half = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.geom_quat[g])
        corners = centre + signs * half
        pts.append(m.geom_pos[g] + corners @ rot.reshape(3, 3).T)
    return body, np.vstack(pts)


def quat_yaw(q) -> float:
    """Heading (rad, wrapped to (-π, π]) of a (w, x, y, z) quaternion: the yaw of its x axis."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


class RobotReadout:
    """Readings of a :class:`~sawbench.sim.robot.SimRobot` (``model``, ``data`` and its indices)."""

    def base_position(self) -> np.ndarray:
        """World xyz of the base body (m)."""
        return self.data.xpos[self.base_id].copy()

    def base_yaw(self) -> float:
        """Heading of the base body (rad, wrapped to (-π, π]); callers unwrap."""
        return quat_yaw(self.data.xquat[self.base_id])

    def base_tilt_deg(self) -> float:
        """Angle between the base body's z axis and the vertical (deg)."""
        zz = float(self.data.xmat[self.base_id, 8])
        zz = 1.0 if zz > 1.0 else -1.0 if zz < -1.0 else zz   # (a NaN stays a NaN)
        return math.degrees(math.acos(zz))

    def foot_points(self) -> dict[str, np.ndarray]:
        """Per foot, (k, 3) world points outlining its sole."""
        d, out = self.data, {}
        for name, (body, pts) in self._sole.items():
            out[name] = d.xpos[body] + pts @ d.xmat[body].reshape(3, 3).T
        return out

    def non_foot_contacts(self) -> list[str]:
        """Names of bodies other than the feet (and allowed bodies) touching the floor."""
        m, d = self.model, self.data
        ncon, floor = d.ncon, self.floor_id
        if ncon == 0 or floor < 0:
            return []
        # Called every controller period; a loop over the few contacts as Python numbers
        # is several times faster than vectorising over them.
        contact, ok = d.contact, self._contact_ok
        names = set()
        for (g1, g2), dist in zip(contact.geom[:ncon].tolist(), contact.dist[:ncon].tolist()):
            if not dist <= 0:
                continue
            if g1 == floor:
                other = g2
            elif g2 == floor:
                other = g1
            else:
                continue
            if other not in ok:
                names.add(m.body(int(m.geom_bodyid[other])).name)
        return sorted(names)

    def fall_reason(self) -> Optional[str]:
        """Why the robot counts as fallen by the profile's criteria, or None if upright."""
        fall = self.profile.fall
        z = float(self.data.xpos[self.base_id, 2])
        if fall.base_height_min_m is not None and z < fall.base_height_min_m:
            return f"base height {z:.3f} m below {fall.base_height_min_m} m"
        if fall.tilt_max_deg is not None:
            tilt = self.base_tilt_deg()
            if tilt > fall.tilt_max_deg:
                return f"base tilt {tilt:.1f} deg above {fall.tilt_max_deg} deg"
        if fall.non_foot_contact:
            bodies = self.non_foot_contacts()
            if bodies:
                return f"non-foot body touching the floor: {', '.join(bodies)}"
        return None

    def drive_torque_nm(self) -> np.ndarray:
        """Per actuator, the full joint-side torque the drive applied in the last physics step."""
        return self.drive.torque_nm.copy()

    def joint_velocity_rad_s(self) -> np.ndarray:
        """Per actuator, the joint-side velocity (rad/s)."""
        return self.data.qvel[self.qvel_idx].copy()

    def actuator_names(self) -> list[str]:
        """Profile actuator names, in controller order."""
        return [self.model.actuator(int(a)).name for a in self.actuator_ids]

    def joint_names(self) -> list[str]:
        """Names of the joints the actuators drive, in controller order."""
        return [self.model.joint(int(j)).name for j in self.joint_ids]

    def joint_position_rad(self) -> np.ndarray:
        """Per actuator, the position of its joint (rad, or m for a slide joint)."""
        return self.data.qpos[self.qpos_idx].copy()

    def base_velocity(self) -> np.ndarray:
        """The base body's (vx, vy, vz, wx, wy, wz) at its origin, world frame (m/s, rad/s)."""
        d, b, v = self.data, self.base_id, self._velocity6
        # MuJoCo gives a body's velocity at its centre of mass; move it to the body's origin
        # (called every controller period for the trace: the cross product ω × r written out)
        mujoco.mj_objectVelocity(self.model, d, _OBJ.mjOBJ_BODY, b, v, 0)
        wx, wy, wz, vx, vy, vz = v.tolist()
        rx, ry, rz = (d.xpos[b] - d.xipos[b]).tolist()
        return np.array([vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx, wx, wy, wz])

    def foot_contacts(self) -> np.ndarray:
        """Per foot (profile order), True when one of its geoms touches the floor.

        Without a floor geom in the profile, any contact of a foot geom with a geom of
        another foot's or of no foot counts.
        """
        d, out = self.data, np.zeros(len(self._foot_index), dtype=bool)
        ncon, floor, feet = d.ncon, self.floor_id, self._foot_of_geom
        if ncon == 0:
            return out
        contact = d.contact
        for (g1, g2), dist in zip(contact.geom[:ncon].tolist(), contact.dist[:ncon].tolist()):
            if not dist <= 0:
                continue
            for mine, other in ((g1, g2), (g2, g1)):
                foot = feet.get(mine)
                if foot is not None and (other == floor if floor >= 0 else feet.get(other) != foot):
                    out[foot] = True
        return out

    def foot_names(self) -> list[str]:
        """The profile's foot names, in the order of :meth:`foot_contacts`."""
        return list(self._foot_index)
