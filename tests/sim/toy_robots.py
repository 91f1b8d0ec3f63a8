"""Two tiny robots whose outcomes can be worked out by hand, for the simulate tests.

- ``glider``: a 12 kg body on x/y slides and a yaw hinge (no contact, no gravity effect),
  two feet 0.45 m to either side. Its controller tracks the commanded velocity with a
  first-order lag, so a walk of v for Δt ends exactly v·Δt away (the lag at the start is
  recovered at the stop), a turn of ω for Δt rotates ω·Δt, and the positive work of the
  walking window is the kinetic energy gained, ½·m·|v|².
- ``post``: a 1.2 m tall, 0.2 m wide free-standing column. It stays up under a weak pull
  (below the static tipping force m·g·a/h) and falls over under a strong one.

Controllers are importable as ``toy_robots:GliderController`` etc., so worker processes
(and Dask workers with this folder on PYTHONPATH) can build them from a spec string.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

GLIDER_XML = """\
<mujoco model="glider">
  <option timestep="0.002"/>
  <worldbody>
    <geom name="floor" type="plane" size="50 50 0.1"/>
    <body name="base" pos="0 0 0.6">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <geom name="torso" type="box" size="0.1 0.1 0.1" mass="10" contype="0" conaffinity="0"/>
      <site name="rope" pos="0 0 0.4"/>
      <body name="left_foot" pos="0 0.45 -0.55">
        <geom type="box" size="0.1 0.05 0.02" mass="1" contype="0" conaffinity="0"/>
      </body>
      <body name="right_foot" pos="0 -0.45 -0.55">
        <geom type="box" size="0.1 0.05 0.02" mass="1" contype="0" conaffinity="0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="fx" joint="x"/>
    <motor name="fy" joint="y"/>
    <motor name="tz" joint="yaw"/>
  </actuator>
</mujoco>
"""

GLIDER_PROFILE = """\
schema_version: 1
name: glider
model: {mjcf: glider.xml}
base_body: base
feet:
  - {name: left, bodies: [left_foot]}
  - {name: right, bodies: [right_foot]}
rope: {site: rope}
actuation: {mode: torque}
standing_pose:
  joint_positions_rad: {yaw: %(yaw)s}
fall:
  base_height_min_m: 0.3
  non_foot_contact: false
"""

POST_XML = """\
<mujoco model="post">
  <option timestep="0.002"/>
  <worldbody>
    <geom name="floor" type="plane" size="50 50 0.1"/>
    <body name="base" pos="0 0 0.6">
      <freejoint/>
      <geom name="column" type="box" size="0.1 0.1 0.6" mass="10"/>
      <site name="rope" pos="0 0 0.4"/>
      <body name="flag" pos="0 0 0.6">
        <joint name="flag" type="hinge" axis="0 0 1"/>
        <geom type="box" size="0.02 0.02 0.02" mass="0.01" contype="0" conaffinity="0"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor name="flag" joint="flag"/></actuator>
</mujoco>
"""

POST_PROFILE = """\
schema_version: 1
name: post
model: {mjcf: post.xml}
base_body: base
feet:
  - {name: sole, geoms: [column]}
rope: {site: rope}
actuation: {mode: torque}
standing_pose:
  base_position_m: [0, 0, 0.6]
fall:
  tilt_max_deg: 45
  non_foot_contact: false
"""

#: Glider mass (kg) and the distance of its outermost sole point from the base (m).
GLIDER_MASS_KG = 12.0
GLIDER_FOOT_REACH_M = math.hypot(0.1, 0.45 + 0.05)


def write_glider(folder: Path, yaw_rad: float = 0.7) -> Path:
    """Write the glider's model and profile into ``folder``; returns the profile path."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "glider.xml").write_text(GLIDER_XML)
    path = folder / "glider.yaml"
    path.write_text(GLIDER_PROFILE % {"yaw": yaw_rad})
    return path


def write_post(folder: Path) -> Path:
    """Write the post's model and profile into ``folder``; returns the profile path."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "post.xml").write_text(POST_XML)
    path = folder / "post.yaml"
    path.write_text(POST_PROFILE)
    return path


class GliderController:
    """Force/torque proportional to the velocity error (time constant ``lag_s``)."""

    rate_hz = 50.0

    def __init__(self, lag_s: float = 0.1):
        self.lag_s = lag_s

    def reset(self, model, seed: int) -> None:
        import mujoco
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        self.gain = np.diag(full)[:3] / self.lag_s   # mass, mass, yaw inertia over the lag

    def act(self, obs, command) -> np.ndarray:
        yaw = obs.qpos[2]
        c, s = math.cos(yaw), math.sin(yaw)
        target = np.array([c * command.vx_m_s - s * command.vy_m_s,
                           s * command.vx_m_s + c * command.vy_m_s, command.yaw_rate_rad_s])
        return self.gain * (target - obs.qvel[:3])


class ZeroController:
    """Does nothing (for the passive post)."""

    rate_hz = 50.0

    def reset(self, model, seed: int) -> None:
        pass

    def act(self, obs, command) -> np.ndarray:
        return np.zeros(1)


class ExplodingController(GliderController):
    """Returns NaN torques after 0.5 s, as a diverged policy would (not a fall)."""

    def act(self, obs, command) -> np.ndarray:
        if obs.time_s > 0.5:
            return np.full(3, np.nan)
        return super().act(obs, command)
