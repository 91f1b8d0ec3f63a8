"""The simulated robot: a MuJoCo model driven through its profile's drive law.

:class:`SimRobot` is what the simulated procedures (push, rotation, velocity) work
with: reset to the standing pose, step with controller targets, read where the base,
the feet and the rope point are, pull on the rope, and ask whether the robot fell. The
readings (base, feet, contacts, falls, drive torques) are inherited from
:class:`~sawbench.sim.readout.RobotReadout`, the rope from :class:`~sawbench.sim.rope.RopePull`.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Optional

import mujoco
import numpy as np

from ..errors import SimulationError, ValidationError
from .controller import Observation
from .drives import Drive, PDDrive, TorqueDrive, rpm_to_rad_s
from .limits import torque_limits
from .profile import RobotProfile, resolve_profile
from .readout import RobotReadout, quat_yaw, sole_points  # noqa: F401 (quat_yaw: part of this module's API)
from .rope import RopePull
from .variation import Variation

_OBJ = mujoco.mjtObj
#: MuJoCo's instability warnings. On a bad qacc, qpos or qvel MuJoCo resets the state to
#: the model's reference pose and carries on; on a bad ctrl it zeroes all controls. Either
#: way a trial would silently go on; the counters in ``data.warning`` survive the reset.
_BLOWUP_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADCTRL,
                    mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL)
_BLOWUP_IDX = np.array([int(w) for w in _BLOWUP_WARNINGS])


def _finite(values: np.ndarray) -> bool:
    """True when every value is finite (a dot product first: non-finite when any value is, or
    huge; only then each value is looked at)."""
    return math.isfinite(values.dot(values)) or bool(np.isfinite(values).all())


def _id(model: mujoco.MjModel, kind, name: str, what: str, profile: RobotProfile) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise ValidationError(f"robot {profile.name!r}: {what} {name!r} is not in the model "
                              f"{profile.mjcf_path().name}")
    return idx


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` about world z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


class SimRobot(RobotReadout, RopePull):
    """A robot profile instantiated in MuJoCo (see the shared contract in the docs)."""

    def __init__(self, profile: RobotProfile, variation: Optional[Variation] = None):
        self.profile = profile
        self.variation = variation or Variation()
        path = profile.mjcf_path()
        try:
            self.model = mujoco.MjModel.from_xml_path(str(path))
        except Exception as exc:  # mujoco raises ValueError with the parser's message
            raise SimulationError(f"robot {profile.name!r}: cannot load {path}: {exc}") from None
        m = self.model
        if profile.model.timestep_s is not None:
            m.opt.timestep = profile.model.timestep_s
        if profile.model.clear_disable_flags:
            m.opt.disableflags = 0
        self.data = mujoco.MjData(m)
        self._override_masses()
        self.physics_dt_s = float(m.opt.timestep)
        self._resolve_indices()
        # The model as compiled, so a reused robot can take a new variation (set_variation).
        # Shared with the siblings (lock-step slots on this model): whether its masses differ
        # from the compiled ones.
        self._model_state = {"masses_changed": False}
        self._nominal = {"geom_friction": m.geom_friction.copy(), "body_mass": m.body_mass.copy(),
                         "body_inertia": m.body_inertia.copy()}
        self.drive = self._make_drive()
        self.drive.bind(self.data, self.actuator_ids)
        self._apply_variation()
        self.mass_kg = float(m.body_mass.sum())
        self._force = None
        self._xfrc_row = self.data.xfrc_applied[self.rope_body_id]
        self._velocity6 = np.zeros(6)
        self._rope_local = None
        self.reset(0, noise=False)
        self._rope_local = self._rope_offset()
        self.reset(0)

    @classmethod
    def from_profile(cls, profile: "RobotProfile | str | Path", variation: Optional[Variation] = None) -> "SimRobot":
        """A robot from a profile object, a shipped profile name, or a YAML path."""
        return cls(resolve_profile(profile), variation)

    def sibling(self) -> "SimRobot":
        """A robot on this robot's model with an ``MjData``, a drive and a rope of its own.

        The model is shared: a variation set on either (:meth:`set_variation`) changes it
        for both, so lock-step slots put their own variation back before stepping
        (:class:`sawbench.sim.backend.MujocoBatch`). The drive is a clone of this one (gains
        a controller set included).
        """
        twin = copy.copy(self)
        twin.data = mujoco.MjData(self.model)
        twin.drive = self.drive.clone()
        twin.drive.bind(twin.data, self.actuator_ids)
        twin._xfrc_row = twin.data.xfrc_applied[self.rope_body_id]
        twin._velocity6 = np.zeros(6)
        twin._force = None
        twin.reset(0)
        return twin

    # -- construction ------------------------------------------------------------------

    def _resolve_indices(self) -> None:
        m, p = self.model, self.profile
        names = p.actuation.actuators
        if names is None:
            self.actuator_ids = np.arange(m.nu)
        else:
            self.actuator_ids = np.array([_id(m, _OBJ.mjOBJ_ACTUATOR, n, "actuator", p) for n in names], dtype=int)
        self.n_actuators = len(self.actuator_ids)
        if self.n_actuators == 0:
            raise ValidationError(f"robot {p.name!r}: the model has no actuators")
        joints = []
        for a in self.actuator_ids:
            if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                raise ValidationError(f"robot {p.name!r}: actuator {m.actuator(a).name!r} does not drive a joint")
            joints.append(int(m.actuator_trnid[a, 0]))
        self.joint_ids = np.array(joints, dtype=int)
        self.qpos_idx = m.jnt_qposadr[self.joint_ids].copy()
        self.qvel_idx = m.jnt_dofadr[self.joint_ids].copy()
        self.base_id = _id(m, _OBJ.mjOBJ_BODY, p.base_body, "base_body", p)
        # The base's orientation lives in its free or ball joint, if it has one.
        self._base_quat_adr = None
        for j in range(m.body_jntnum[self.base_id]):
            jid = m.body_jntadr[self.base_id] + j
            if m.jnt_type[jid] == mujoco.mjtJoint.mjJNT_FREE:
                self._base_quat_adr = int(m.jnt_qposadr[jid]) + 3
                self._base_pos_adr = int(m.jnt_qposadr[jid])
            elif m.jnt_type[jid] == mujoco.mjtJoint.mjJNT_BALL:
                self._base_quat_adr = int(m.jnt_qposadr[jid])
        self.foot_body_ids: dict[str, list[int]] = {}
        self.foot_geom_ids: set[int] = set()
        self._sole: dict[str, tuple[int, np.ndarray]] = {}
        for foot in p.feet:
            bodies = [_id(m, _OBJ.mjOBJ_BODY, b, f"feet[{foot.name}] body", p) for b in foot.bodies]
            geoms = [_id(m, _OBJ.mjOBJ_GEOM, g, f"feet[{foot.name}] geom", p) for g in foot.geoms]
            self.foot_body_ids[foot.name] = bodies
            self.foot_geom_ids.update(geoms)
            for b in bodies:
                self.foot_geom_ids.update(np.flatnonzero(m.geom_bodyid == b).tolist())
            self._sole[foot.name] = sole_points(m, foot, bodies, geoms, p.name)
        # Each foot's geoms (its listed geoms and every geom of its bodies), for the contacts.
        self._foot_index = {name: i for i, name in enumerate(self.foot_body_ids)}
        self._foot_of_geom: dict[int, int] = {}
        for foot in p.feet:
            i = self._foot_index[foot.name]
            for g in [_id(m, _OBJ.mjOBJ_GEOM, g, f"feet[{foot.name}] geom", p) for g in foot.geoms]:
                self._foot_of_geom[int(g)] = i
            for b in self.foot_body_ids[foot.name]:
                for g in np.flatnonzero(m.geom_bodyid == b).tolist():
                    self._foot_of_geom.setdefault(int(g), i)
        self.floor_id = mujoco.mj_name2id(m, _OBJ.mjOBJ_GEOM, p.model.floor_geom)
        if self.floor_id < 0 and p.fall.non_foot_contact:
            raise ValidationError(f"robot {p.name!r}: model.floor_geom {p.model.floor_geom!r} is not in the model")
        self.allowed_contact_bodies = {self.foot_body_ids[f][i] for f in self.foot_body_ids
                                       for i in range(len(self.foot_body_ids[f]))}
        for b in p.fall.allowed_contact_bodies:
            self.allowed_contact_bodies.add(_id(m, _OBJ.mjOBJ_BODY, b, "fall.allowed_contact_bodies", p))
        # The geoms whose touching the floor is not a fall (of the feet and allowed bodies).
        self._contact_ok = {int(g) for g in np.flatnonzero(np.isin(m.geom_bodyid, sorted(self.allowed_contact_bodies)))}
        self._contact_ok.update(int(g) for g in self.foot_geom_ids)
        rope = p.rope
        if rope.site is not None:
            self._rope_site = _id(m, _OBJ.mjOBJ_SITE, rope.site, "rope site", p)
            self.rope_body_id = int(m.site_bodyid[self._rope_site])
        else:
            self._rope_site = None
            self.rope_body_id = _id(m, _OBJ.mjOBJ_BODY, rope.body, "rope body", p)

    def _override_masses(self) -> None:
        """The profile's ``model.body_mass_kg``: each body's mass replaced, its inertia scaled with it."""
        m, p = self.model, self.profile
        for name, kg in p.model.body_mass_kg.items():
            b = _id(m, _OBJ.mjOBJ_BODY, name, "model.body_mass_kg body", p)
            if m.body_mass[b] > 0:
                m.body_inertia[b] *= kg / m.body_mass[b]
            m.body_mass[b] = kg
        if p.model.body_mass_kg:
            mujoco.mj_setConst(m, self.data)   # subtree masses and the derived constants follow

    def _make_drive(self) -> Drive:
        m, act = self.model, self.profile.actuation
        ids = self.actuator_ids
        gear = m.actuator_gear[ids, 0].copy()
        # the tightest of actuatorfrcrange, forcerange, ctrlrange × gear and torque_limit_nm
        self.torque_limits = torque_limits(m, ids, act.torque_limit_nm)
        low, high = self.torque_limits.ctrl_low, self.torque_limits.ctrl_high
        delay = act.delay_steps + self.variation.delay_steps
        if act.mode == "torque":
            return TorqueDrive(self.qpos_idx, self.qvel_idx, gear, low, high, delay)
        speed = None
        if act.speed_torque_limit:
            speed = rpm_to_rad_s(m.actuator_user[ids, 0]) if m.nuser_actuator > 0 else None
            if speed is None or np.any(speed <= 0):
                raise ValidationError(f"robot {self.profile.name!r}: actuation.speed_torque_limit needs the "
                                      "motor's no-load speed in RPM as each actuator's `user` value")
            if not np.all(np.isfinite(high)):
                raise ValidationError(f"robot {self.profile.name!r}: actuation.speed_torque_limit needs a "
                                      "finite torque limit per actuator (ctrlrange or torque_limit_nm)")
        drive = PDDrive(self.qpos_idx, self.qvel_idx, gear, low, high, act.kp, act.kd, delay,
                        kd_as_joint_damping=act.kd_as_joint_damping, max_motor_speed_rad_s=speed)
        self._sync_damping(drive)
        return drive

    def _sync_damping(self, drive: Drive) -> None:
        if isinstance(drive, PDDrive) and drive.kd_as_joint_damping:
            self.model.dof_damping[self.qvel_idx] = drive.kd

    def set_pd_gains(self, kp, kd) -> None:
        """Replace the PD gains (a policy spec may state the gains it was trained with)."""
        if not isinstance(self.drive, PDDrive):
            raise ValidationError(f"robot {self.profile.name!r} is torque-driven; a controller cannot set PD gains")
        self.drive.set_gains(kp, kd)
        self._sync_damping(self.drive)

    def use_pd_drive(self, kp, kd) -> None:
        """Run the motors through the PD law with these gains (a policy of setpoints on a torque-driven
        robot): the same actuators, gear, torque limits and delay as the torque drive."""
        d = self.drive
        self.drive = PDDrive(d.qpos_idx, d.qvel_idx, d.gear, d.ctrl_low, d.ctrl_high, kp, kd, d.delay_steps)
        self.drive.bind(self.data, self.actuator_ids)

    def _apply_variation(self) -> None:
        v, m = self.variation, self.model
        if v.friction_scale != 1.0:
            m.geom_friction[:, 0] *= v.friction_scale
        if v.mass_scale != 1.0:
            m.body_mass[1:] *= v.mass_scale
            m.body_inertia[1:] *= v.mass_scale
        if v.mass_scale != 1.0 or self._model_state["masses_changed"]:
            # derived constants (subtree masses, inverse weights) follow the new masses; without
            # this MuJoCo's centre of mass and its Jacobian would be off by the mass scale
            mujoco.mj_setConst(m, self.data)
        self._model_state["masses_changed"] = v.mass_scale != 1.0

    def set_variation(self, variation: Optional[Variation]) -> None:
        """Give this robot ``variation`` in place of its current one.

        Friction, masses, inertias and the actuation delay become exactly what
        ``SimRobot.from_profile(profile, variation=variation)`` would build (the scaling
        starts again from the compiled model, so variations never compound); the
        joint-position noise applies from the next :meth:`reset`. PD gains a controller
        set with :meth:`set_pd_gains` are kept. Resets the robot to the standing pose
        (seed 0), as construction does.
        """
        m, nominal = self.model, self._nominal
        m.geom_friction[:] = nominal["geom_friction"]
        m.body_mass[:] = nominal["body_mass"]
        m.body_inertia[:] = nominal["body_inertia"]
        self.variation = variation or Variation()
        self._apply_variation()
        self.drive.set_delay(self.profile.actuation.delay_steps + self.variation.delay_steps)
        self.mass_kg = float(m.body_mass.sum())
        self.reset(0)

    # -- episode -------------------------------------------------------------------------

    def standing_qpos(self) -> np.ndarray:
        """The standing pose as a full qpos vector (before noise)."""
        m, pose = self.model, self.profile.standing_pose
        if pose.qpos is not None:
            if len(pose.qpos) != m.nq:
                raise ValidationError(f"robot {self.profile.name!r}: standing_pose.qpos has {len(pose.qpos)} "
                                      f"values, the model has nq={m.nq}")
            q = np.array(pose.qpos, dtype=float)
        else:
            q = m.qpos0.copy()
            if pose.base_position_m is not None:
                if getattr(self, "_base_pos_adr", None) is None:
                    raise ValidationError(f"robot {self.profile.name!r}: standing_pose.base_position_m needs "
                                          "a free joint on the base body; give standing_pose.qpos instead")
                q[self._base_pos_adr:self._base_pos_adr + 3] = pose.base_position_m
            for name, value in pose.joint_positions_rad.items():
                jid = _id(m, _OBJ.mjOBJ_JOINT, name, "standing_pose joint", self.profile)
                q[m.jnt_qposadr[jid]] = value
        if pose.base_yaw_rad and self._base_quat_adr is not None:
            q[self._base_quat_adr:self._base_quat_adr + 4] = yaw_quat(pose.base_yaw_rad)
        return q

    def reset(self, seed: int, noise: bool = True) -> None:
        """Standing pose (+ seeded joint-position noise from the variation), zero velocity."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        q = self.standing_qpos()
        if noise and self.variation.init_qpos_noise > 0:
            rng = np.random.default_rng(seed)
            q[self.qpos_idx] += rng.normal(0.0, self.variation.init_qpos_noise, self.n_actuators)
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        self.drive.reset()
        self._force = None

    def observation(self) -> Observation:
        """A copy of the current state for the controller."""
        d = self.data
        return Observation(time_s=float(d.time), qpos=d.qpos.copy(), qvel=d.qvel.copy(),
                           sensordata=d.sensordata.copy())

    def step(self, targets: np.ndarray, n_substeps: int,
             record: bool = False) -> Optional[tuple[np.ndarray, np.ndarray]]:
        """Hold ``targets`` for ``n_substeps`` physics steps through the drive law.

        With ``record``, returns ``(torque, qvel)``: the joint-side drive torque of every
        physics step, shape (n, actuators), and the joint velocities at the start of every
        step and after the last one, shape (n + 1, actuators); these are the drive's
        buffers, valid until the next call (copy what you keep). Without it returns None,
        and a drive whose command does not depend on the state (an undelayed torque drive)
        is stepped by MuJoCo alone, n steps in one call.

        Raises :class:`SimulationError` when the simulation blows up (non-finite state,
        or a MuJoCo instability warning during these steps): that is an error of the
        trial, never a fall. The check runs once per call: MuJoCo's warning counters
        and a non-finite state persist, so nothing that happened in between is missed.
        """
        targets = np.asarray(targets, dtype=float)
        if targets.shape != (self.n_actuators,):
            raise SimulationError(f"controller returned targets of shape {targets.shape}; robot "
                                  f"{self.profile.name!r} expects ({self.n_actuators},)")
        if not _finite(targets):
            raise SimulationError(f"controller returned non-finite targets at t={self.data.time:.3f} s")
        if n_substeps < 1:
            return None
        m, d, drive = self.model, self.data, self.drive
        t0 = d.time
        before = self._warnings()
        recorded = None
        if not drive.state_dependent and drive.delay_steps == 0 and self._force is None and not record:
            # Nothing to do between the physics steps: let MuJoCo run them in one call.
            drive.hold(d, targets)
            mujoco.mj_step(m, d, n_substeps)
        else:
            recorded = drive.advance(m, d, targets, n_substeps,
                                     self._apply_force if self._force is not None else None, record)
        self._check_blowup(t0, n_substeps, before)
        return recorded

    def _warnings(self) -> list[int]:
        """MuJoCo's counts of the instability warnings (a view of the data's counters, bound once)."""
        d = self.data
        if getattr(self, "_warning_data", None) is not d:
            self._warning_data, self._warning_counts = d, d.warning.number
        return self._warning_counts[_BLOWUP_IDX].tolist()

    def _check_blowup(self, t0: float, n: int, before: list) -> None:
        d = self.data
        now = self._warnings()
        bad = [w.name for w, a, b in zip(_BLOWUP_WARNINGS, now, before) if a != b] if now != before else []
        if not (_finite(d.qpos) and _finite(d.qvel)):
            bad.append("non-finite state")
        # A time other than t0 + n·dt means MuJoCo reset the state in between.
        if abs(d.time - (t0 + n * self.physics_dt_s)) > 0.5 * self.physics_dt_s:
            bad.append("MuJoCo reset the state")
        if bad:
            raise SimulationError(f"robot {self.profile.name!r}: simulation became unstable near "
                                  f"t={t0 + n * self.physics_dt_s:.3f} s ({', '.join(bad)})")
