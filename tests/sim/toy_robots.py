"""Two tiny robots whose outcomes can be worked out by hand, for the simulate tests.

- ``glider``: a 12 kg body on x/y slides and a yaw hinge (no contact, no gravity effect),
  two feet 0.45 m to either side. Its controller tracks the commanded velocity with a
  first-order lag, so a walk of v for Δt ends exactly v·Δt away (the lag at the start is
  recovered at the stop), a turn of ω for Δt rotates ω·Δt, and the positive work of the
  walking window is the kinetic energy gained, ½·m·|v|².
- ``post``: a 1.2 m tall, 0.2 m wide free-standing column. It stays up under a weak pull
  (below the static tipping force m·g·a/h) and falls over under a strong one.
- ``hopper2``: a free-floating 8 kg torso on two hinged legs with box soles, two hip
  motors (gear 10, ctrl ±3, 600 rpm), for SimRobot, the drive laws and the checkers.
- ``leg``: one three-joint leg hanging from a fixed base, its sole on the floor (contact,
  gravity and motor speeds where the speed-torque limit bites), for the drive-law tests.

Every test takes its MuJoCo models from this module.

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

#: hopper2's profile is a template: ``rope``, ``actuation`` and ``yaw`` are filled in.
HOPPER2_XML = """\
<mujoco model="hopper2">
  <option timestep="0.001"/>
  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.1"/>
    <body name="base" pos="0 0 0.6">
      <freejoint/>
      <geom name="torso" type="box" size="0.1 0.15 0.1" mass="8"/>
      <site name="rope" pos="0.05 0 0.2"/>
      <body name="lleg" pos="0 0.1 -0.1">
        <joint name="lhip" type="hinge" axis="0 1 0" damping="0.3"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.38" size="0.02" mass="1"/>
        <body name="lfoot" pos="0 0 -0.4">
          <geom name="lsole" type="box" size="0.08 0.04 0.01" mass="0.5"/>
        </body>
      </body>
      <body name="rleg" pos="0 -0.1 -0.1">
        <joint name="rhip" type="hinge" axis="0 1 0" damping="0.3"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.38" size="0.02" mass="1"/>
        <body name="rfoot" pos="0 0 -0.4">
          <geom name="rsole" type="box" size="0.08 0.04 0.01" mass="0.5"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="lhip" joint="lhip" gear="10" ctrllimited="true" ctrlrange="-3 3" user="600"/>
    <motor name="rhip" joint="rhip" gear="10" ctrllimited="true" ctrlrange="-3 3" user="600"/>
  </actuator>
</mujoco>
"""

HOPPER2_PROFILE = """\
schema_version: 1
name: hopper2
model: {mjcf: hopper2.xml}
base_body: base
feet:
  - {name: left, bodies: [lfoot]}
  - {name: right, bodies: [rfoot]}
rope: %(rope)s
actuation: %(actuation)s
standing_pose:
  base_position_m: [0, 0, 0.515]
  base_yaw_rad: %(yaw)s
fall:
  base_height_min_m: 0.4
  tilt_max_deg: 40
  non_foot_contact: true
"""

# A leg hanging from a fixed base, swinging its foot along the floor: contacts, gravity,
# and motor speeds high enough for the speed-torque limit to bite. The third actuator
# drives a joint the profile may leave out. The profile's ``actuation`` is filled in.
LEG_XML = """\
<mujoco model="leg">
  <option timestep="0.001"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="base" pos="0 0 0.62">
      <geom type="box" size="0.05 0.05 0.05" mass="5"/>
      <body name="thigh">
        <joint name="hip" type="hinge" axis="0 1 0" damping="0.2"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.02" mass="1"/>
        <body name="shin" pos="0 0 -0.3">
          <joint name="knee" type="hinge" axis="0 1 0" damping="0.2"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.02" mass="0.7"/>
          <body name="foot" pos="0 0 -0.31">
            <joint name="ankle" type="hinge" axis="0 1 0"/>
            <geom name="sole" type="box" size="0.06 0.03 0.01" mass="0.3"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip" joint="hip" gear="10" ctrllimited="true" ctrlrange="-2 2" user="300"/>
    <motor name="knee" joint="knee" gear="20" ctrllimited="true" ctrlrange="-1.5 1.5" user="200"/>
    <motor name="ankle" joint="ankle" gear="5" ctrllimited="true" ctrlrange="-1 1" user="400"/>
  </actuator>
</mujoco>
"""

LEG_PROFILE = """\
schema_version: 1
name: leg
model: {mjcf: leg.xml}
base_body: base
feet: [{name: foot, bodies: [foot]}]
rope: {body: thigh, height_m: 0.5}
actuation: %(actuation)s
standing_pose: {qpos: [0.3, -0.6, 0.3]}
fall: {non_foot_contact: false}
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


def write_hopper2(folder: Path, rope: str = "{site: rope}", actuation: str = "{mode: torque}",
                  yaw: float = 0.0, xml: str = HOPPER2_XML, extra: str = "") -> Path:
    """Write hopper2's model (``xml``, by default :data:`HOPPER2_XML`) and profile into
    ``folder``; ``extra`` is appended to the profile. Returns the profile path."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "hopper2.xml").write_text(xml)
    path = folder / "hopper2.yaml"
    path.write_text(HOPPER2_PROFILE % {"rope": rope, "actuation": actuation, "yaw": yaw} + extra)
    return path


def write_leg(folder: Path, actuation: str, xml: str = LEG_XML) -> Path:
    """Write the leg's model and profile (with ``actuation``) into ``folder``; returns the profile path."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "leg.xml").write_text(xml)
    path = folder / "leg.yaml"
    path.write_text(LEG_PROFILE % {"actuation": actuation})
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


def simulate_exploding_glider(folder: Path):
    """One rotation trial of the glider under :class:`ExplodingController`, simulated in
    ``folder``: (campaign, simulation summary). The trial aborts on a numerical blow-up."""
    from sawbench.campaign import plan_campaign
    from sawbench.sim import runner

    profile = write_glider(folder / "glider")
    (folder / "r.yaml").write_text("test: rotation\ndurations_s: [1]\ntrials: 1\nsettle_s: 1\n")
    c = plan_campaign([folder / "r.yaml"], ["boom"], folder / "camp")
    s = runner.simulate_campaign(c.path, robot=str(profile), controller="toy_robots:ExplodingController",
                                 progress=False)
    return c, s
