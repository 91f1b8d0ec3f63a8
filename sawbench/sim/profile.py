"""Robot profiles: what sawbench needs to know about a simulated robot, as YAML.

A profile names the MuJoCo model, the base body, the feet, the rope attachment point,
the actuators and how controller outputs reach them, the standing pose and the fall
criteria. It is validated like a protocol (pydantic, unknown fields rejected, errors
name the file and line); :func:`sawbench.sim.checker.check_profile` then checks it
against the model itself (unknown body, wrong actuator count, ...).

Example (a torque-driven biped whose rope is tied to a site)::

    schema_version: 1
    name: default_biped
    model:
      mjcf: biped.xml              # relative to this file; ${ENV_VAR} is expanded
    base_body: pelvis
    feet:
      - {name: left, bodies: [left_foot]}
      - {name: right, bodies: [right_foot]}
    rope: {site: rope}             # or {body: torso, height_m: 1.22}
    actuation:
      mode: torque                 # controller outputs are joint torques in N·m
    standing_pose:
      base_position_m: [0, 0, 0.9]
      joint_positions_rad: {left_knee: 0.3, right_knee: 0.3}
    fall:
      base_height_min_m: 0.5
      tilt_max_deg: 60
      non_foot_contact: true
    controllers: {default: "sawbench.robots.default_biped.controller:make_controller"}
    default_controller: default

Paths (``model.mjcf`` and controller spec files) may be a single string or a list of
candidates; the first one that exists is used, so one profile serves several layouts
(e.g. an extracted model folder and a full roadrunner checkout).

A variant of a robot is a profile that ``extends`` another one (a shipped name or a
profile YAML) and gives only what differs: every section it names replaces the other
profile's, except ``model``, whose fields are merged, so that ``model: {body_mass_kg:
{chest: 23.0}}`` keeps the model and changes one mass (the body's inertia scales with it)::

    schema_version: 1
    name: default_biped_heavy
    extends: default_biped
    model:
      body_mass_kg: {chest: 23.0}

Relative paths of the extended profile stay relative to its own folder.
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, field_validator, model_validator

from ..errors import LookupFailed, ValidationError
from ..yamlio import load_yaml, validate_document
from .specpaths import (  # noqa: F401 (importable from here as before)
    ROBOTS_DIR,
    PathCandidates,
    expand_vars,
    resolve_path,
    robot_entry_points,
    robot_names,
    shipped_profiles,
)

PROFILE_SCHEMA_VERSION = 1


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=False)


class ModelSpec(Strict):
    """Where the MJCF file is and which model options sawbench changes after loading."""

    mjcf: PathCandidates = Field(description="MJCF path, or candidates (first existing wins); "
                                 "relative to the profile file, ${ENV_VAR} expanded.")
    timestep_s: Optional[float] = Field(None, gt=0, le=0.02, description="Override of opt.timestep.")
    clear_disable_flags: bool = Field(False, description="Set opt.disableflags to 0 (roadrunner turns midphase back on).")
    floor_geom: str = Field("floor", description="Name of the ground geom (for contact-based fall detection).")
    body_mass_kg: dict[str, float] = Field(
        default_factory=dict, description="Masses (kg) replacing the model's, per body name; each body's "
                                          "inertia is scaled by the same ratio (its shape is kept).")

    @field_validator("body_mass_kg")
    @classmethod
    def _positive(cls, v):
        bad = [name for name, kg in v.items() if not kg > 0]
        if bad:
            raise ValueError(f"masses must be positive (body {bad[0]!r})")
        return v


class FootSpec(Strict):
    """One foot, given by bodies and/or geoms; its sole outline is used for drift."""

    name: str
    bodies: list[str] = Field(default_factory=list)
    geoms: list[str] = Field(default_factory=list)
    sole_points_m: Optional[list[tuple[float, float, float]]] = Field(
        None, description="Sole outline in the frame of the first body (default: corners of its geoms' bounding boxes).")

    @model_validator(mode="after")
    def _something(self):
        if not self.bodies and not self.geoms:
            raise ValueError(f"foot {self.name!r}: give bodies or geoms")
        if self.sole_points_m is not None and not self.bodies:
            raise ValueError(f"foot {self.name!r}: sole_points_m need a body to be expressed in")
        return self


class RopeSpec(Strict):
    """The rope attachment point: a site, or a body and a height above the ground when standing."""

    site: Optional[str] = None
    body: Optional[str] = None
    height_m: Optional[float] = Field(None, gt=0, le=3)

    @model_validator(mode="after")
    def _one_of(self):
        if self.site is not None and (self.body is not None or self.height_m is not None):
            raise ValueError("give either site, or body and height_m, not both")
        if self.site is None and (self.body is None or self.height_m is None):
            raise ValueError("give site, or both body and height_m")
        return self


FloatOrList = Union[float, list[float]]


class ActuationSpec(Strict):
    """How controller outputs reach the actuators.

    ``torque``: targets are joint-side torques in N·m (ctrl = target / gear).
    ``pd``: targets are joint position setpoints in rad; the drive applies
    τ = kp·(setpoint − q) − kd·q̇ every physics step, limited and delayed as given.
    """

    mode: Literal["torque", "pd"]
    actuators: Optional[list[str]] = Field(None, description="MuJoCo actuator names in controller order (default: all, model order).")
    kp: Optional[FloatOrList] = Field(None, description="N·m/rad, one per actuator or one for all (pd only).")
    kd: Optional[FloatOrList] = Field(None, description="N·m·s/rad (pd only).")
    torque_limit_nm: Optional[FloatOrList] = Field(None, description="Joint-side limit; the tightest of it, the "
                                                   "MJCF's actuatorfrcrange, forcerange and ctrlrange × gear applies.")
    delay_steps: int = Field(0, ge=0, le=100, description="Physics steps between command and application.")
    kd_as_joint_damping: bool = Field(False, description="Apply kd as MuJoCo joint damping (implicit) instead of in τ.")
    speed_torque_limit: bool = Field(False, description="Roadrunner's positive-side motor speed-torque limit, from actuator `user` RPM.")

    @model_validator(mode="after")
    def _gains(self):
        if self.mode == "pd" and (self.kp is None or self.kd is None):
            raise ValueError("mode pd needs kp and kd")
        if self.mode == "torque" and (self.kp is not None or self.kd is not None or self.kd_as_joint_damping):
            raise ValueError("mode torque takes no kp/kd/kd_as_joint_damping")
        return self


class StandingPose(Strict):
    """The standing pose at reset: a full qpos vector, or base position/yaw plus joint angles."""

    qpos: Optional[list[float]] = Field(None, description="Full qpos vector (nq values); base and joints below are then ignored.")
    base_position_m: Optional[tuple[float, float, float]] = None
    base_yaw_rad: float = 0.0
    joint_positions_rad: dict[str, float] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _either(self):
        if self.qpos is not None and (self.base_position_m is not None or self.joint_positions_rad):
            raise ValueError("give qpos, or base_position_m/joint_positions_rad, not both")
        return self


class FallCriteria(Strict):
    """When the robot counts as fallen. Any criterion met = fall."""

    base_height_min_m: Optional[float] = Field(None, description="Base body height (world z) below this = fall.")
    tilt_max_deg: Optional[float] = Field(None, gt=0, le=180, description="Angle between base z axis and vertical above this = fall.")
    non_foot_contact: bool = Field(True, description="Any body other than the feet touching the floor = fall.")
    allowed_contact_bodies: list[str] = Field(default_factory=list, description="Bodies besides the feet that may touch the floor.")


class RewardTargetsSpec(Strict):
    """Robot targets of the training reward (Table I's ``c_h``, ``c_feet``, ``c_arm``, ``t_max``).

    Every field is optional: :mod:`sawbench.envs` derives what is not given from the standing
    pose (base height, feet placement and orientation relative to the base, arm joint
    angles) and from the drives' torque limits (docs/gym.md).
    """

    base_height_m: Optional[float] = Field(None, gt=0, le=3, description="c_h: base height above the ground (m).")
    feet_pos_m: Optional[list[tuple[float, float, float]]] = Field(
        None, min_length=2, max_length=2, description="c_feet: left, right foot origin relative to the base, heading frame (m).")
    feet_rpy_rad: Optional[list[tuple[float, float, float]]] = Field(
        None, min_length=2, max_length=2, description="Feet roll, pitch, yaw in the heading frame (rad).")
    arm_joints: list[str] = Field(default_factory=list, description="Joints of the arm term (none: the term is 1).")
    arm_qpos_rad: Optional[list[float]] = Field(None, description="c_arm, one per arm joint (default: the standing pose).")
    torque_max_nm: Optional[FloatOrList] = Field(None, description="t_max per actuator (default: the drive limits).")
    base_roll_pitch_rad: tuple[float, float] = (0.0, 0.0)

    @model_validator(mode="after")
    def _arm_sizes(self):
        if self.arm_qpos_rad is not None and len(self.arm_qpos_rad) != len(self.arm_joints):
            raise ValueError(f"arm_qpos_rad has {len(self.arm_qpos_rad)} values for {len(self.arm_joints)} arm_joints")
        return self


class RobotProfile(Strict):
    """A robot for ``sawbench simulate``; see the module docstring for an example."""

    schema_version: Literal[1] = PROFILE_SCHEMA_VERSION
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    extends: Optional[str] = Field(None, description="The profile (shipped name or YAML) this one is a variant of.")
    model: ModelSpec
    base_body: str
    feet: list[FootSpec] = Field(min_length=1)
    rope: RopeSpec
    actuation: ActuationSpec
    standing_pose: StandingPose = Field(default_factory=StandingPose)
    fall: FallCriteria
    controllers: dict[str, PathCandidates] = Field(
        default_factory=dict, description="Name -> controller spec YAML (relative to this file) or 'module:attr'.")
    default_controller: Optional[str] = None
    reward_targets: RewardTargetsSpec = Field(default_factory=RewardTargetsSpec,
                                              description="Targets of the training reward (sawbench.envs).")
    batch: int = Field(1, ge=1, le=1024, description="Trials a simulate worker advances together in lock step "
                                                     "by default (1: one trial at a time; docs/simulate.md).")

    _source: Optional[Path] = PrivateAttr(None)
    _sources: list = PrivateAttr(default_factory=list)   # this file, then the files it extends

    @field_validator("feet")
    @classmethod
    def _unique_feet(cls, v):
        names = [f.name for f in v]
        if len(set(names)) != len(names):
            raise ValueError(f"foot names must be unique, got {names}")
        return v

    @model_validator(mode="after")
    def _default_known(self):
        if self.default_controller is not None and self.default_controller not in self.controllers:
            raise ValueError(f"default_controller {self.default_controller!r} is not in controllers "
                             f"({', '.join(self.controllers) or 'none'})")
        return self

    @property
    def source(self) -> Optional[Path]:
        """The YAML file this profile was read from (None if built in code)."""
        return self._source

    @property
    def sources(self) -> list[Path]:
        """The YAML files this profile was made from: its own, then those it extends."""
        return list(self._sources) or ([self._source] if self._source is not None else [])

    @property
    def base_dir(self) -> Path:
        """Folder that relative paths in the profile are resolved against."""
        return self._source.parent if self._source is not None else Path.cwd()

    def mjcf_path(self) -> Path:
        """The MJCF file, with ${ENV_VAR} expanded; raises ValidationError if none exists."""
        return resolve_path(self.model.mjcf, self.base_dir, what=f"robot {self.name!r} model.mjcf")


def profile_from_data(data, name: str, line_map=None, source: Optional[Path] = None) -> RobotProfile:
    """Validate parsed profile data; errors name ``name`` and the line."""
    if not isinstance(data, dict):
        raise ValidationError(f"{name}: expected a mapping of robot profile fields, got {type(data).__name__}")
    version = data.get("schema_version", PROFILE_SCHEMA_VERSION)
    if isinstance(version, int) and version > PROFILE_SCHEMA_VERSION:
        raise ValidationError(f"{name}: schema_version {version} is newer than this sawbench understands "
                              f"({PROFILE_SCHEMA_VERSION}); upgrade sawbench")
    profile = validate_document(RobotProfile, data, name, line_map, "robot profile")
    profile._source = source
    return profile


def load_profile(path: str | Path, _seen: tuple = ()) -> RobotProfile:
    """Read and validate a robot profile YAML file (not yet checked against its model)."""
    path = Path(path).resolve()
    data, lines = load_yaml(path)
    parent = None
    if isinstance(data, dict) and data.get("extends") is not None:
        if path in _seen:
            raise ValidationError(f"{path}: extends itself (through {', '.join(p.name for p in _seen)})")
        parent = _extended(str(data["extends"]), path, lines, _seen + (path,))
        data = _merge(parent, data)
    profile = profile_from_data(data, str(path), lines, source=path)
    profile._sources = [path] + (parent.sources if parent is not None else [])
    return profile


def _extended(name: str, path: Path, lines, seen: tuple) -> RobotProfile:
    """The profile ``name`` (a shipped name, or a YAML path relative to ``path``'s folder) extends."""
    candidate = path.parent / name
    try:
        if candidate.suffix in (".yaml", ".yml") or candidate.is_file():
            return load_profile(candidate, seen)
        shipped = shipped_profiles()
        key = name if name in shipped else name.replace("-", "_")
        if key in shipped:
            return load_profile(shipped[key], seen)
        return resolve_profile(name)
    except LookupFailed as exc:
        raise ValidationError(f"{path}: line {lines.line_of(('extends',)) if lines else '?'}: extends: {exc}") from None


def _absolute(value, base: Path):
    """A path or list of candidate paths made absolute against ``base`` (``${VAR}`` and
    ``module:attr`` left as they are)."""
    if isinstance(value, list):
        return [_absolute(v, base) for v in value]
    text = str(value)
    if text.startswith("$") or Path(text).is_absolute() or (":" in text and not text.endswith((".yaml", ".yml"))):
        return text
    return str(base / text)


def _merge(parent: RobotProfile, child: dict) -> dict:
    """The child's fields over the parent's (``model`` merged field by field)."""
    base = parent.model_dump(mode="json", exclude_unset=True)
    base["model"]["mjcf"] = _absolute(parent.model.mjcf, parent.base_dir)
    base["controllers"] = {k: _absolute(v, parent.base_dir) for k, v in parent.controllers.items()}
    merged = {**base, **{k: v for k, v in child.items() if k != "model"}}
    merged["model"] = {**base["model"], **(child.get("model") or {})}
    if "body_mass_kg" in (child.get("model") or {}):
        merged["model"]["body_mass_kg"] = {**parent.model.body_mass_kg, **child["model"]["body_mass_kg"]}
    return merged


def profile_from_entry_point(name: str) -> Optional[RobotProfile]:
    """The profile the ``sawbench.robots`` entry point ``name`` provides, or None if there is none."""
    ep = robot_entry_points().get(name)
    if ep is None:
        return None
    value = ep.load()
    if callable(value) and not isinstance(value, RobotProfile):
        value = value()
    if isinstance(value, RobotProfile):
        return value
    return load_profile(Path(str(value)))


def resolve_profile(name_or_path: "RobotProfile | str | Path") -> RobotProfile:
    """A profile from a shipped or entry-point name, or a YAML path.

    Names are looked up among the shipped profiles and the ``sawbench.robots`` entry
    points (whose value is a path to a profile YAML or a callable returning one).
    """
    if isinstance(name_or_path, RobotProfile):
        return name_or_path
    text = str(name_or_path)
    path = Path(text)
    if path.suffix in (".yaml", ".yml") or path.is_file():
        return load_profile(path)
    shipped = shipped_profiles()
    if text in shipped:
        return load_profile(shipped[text])
    if text.replace("-", "_") in shipped:
        return load_profile(shipped[text.replace("-", "_")])
    found = profile_from_entry_point(text)
    if found is not None:
        return found
    raise LookupFailed("robot", text, robot_names())
