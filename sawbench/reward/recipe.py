"""Training recipes: episodes, command sampling, pushes and domain randomization, as YAML.

The two recipes of the paper ship as ``sawbench/_recipes/sc.yaml`` (Single Contact) and
``sc_pp.yaml`` (Single Contact++), each field quoting the sentence it comes from
(:func:`shipped_recipe`). :func:`load_recipe` reads any recipe file with file:line:field
errors; :mod:`sawbench.reward.sampling` draws commands, pushes and randomized physics from one.
"""
from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..errors import LookupFailed
from ..yamlio import load_yaml, validate_document

_STRICT = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

#: The five command categories of the paper, in its order, and ``planar`` (x and y, no
#: turning: the "walk" mode of the authors' training code, which the clock recipe draws).
CATEGORIES = ("standing", "sagittal", "lateral", "rotating_in_place", "omnidirectional", "planar")
#: The command components each category draws (x, y, yaw); the others are 0.
CATEGORY_COMPONENTS = {"standing": (0, 0, 0), "sagittal": (1, 0, 0), "lateral": (0, 1, 0),
                       "rotating_in_place": (0, 0, 1), "omnidirectional": (1, 1, 1), "planar": (1, 1, 0)}
#: Recipes shipped with sawbench.
RECIPE_NAMES = ("sc", "sc_pp", "clock")

Range = tuple[float, float]


def _ordered(value: tuple, what: str = "range") -> tuple:
    if value[0] > value[1]:
        raise ValueError(f"{what} [{value[0]}, {value[1]}]: the first value must not exceed the second")
    return value


class Control(BaseModel):
    model_config = _STRICT
    #: Policy period (s).
    dt_s: float = Field(..., gt=0, le=1.0)
    #: PD loop period (s).
    pd_dt_s: float = Field(..., gt=0, le=1.0)
    #: Extra policy rate (Hz) drawn at every step, uniform over the integers: the step then
    #: lasts ``int(physics rate / (1/dt_s + extra))`` physics steps (0, 0: every step is ``dt_s``).
    rate_jitter_hz: tuple[int, int] = (0, 0)

    @model_validator(mode="after")
    def _pd_faster(self):
        if self.pd_dt_s > self.dt_s:
            raise ValueError(f"pd_dt_s ({self.pd_dt_s}) must not exceed dt_s ({self.dt_s})")
        if self.rate_jitter_hz[0] < 0:
            raise ValueError("rate_jitter_hz must not be negative")
        _ordered(self.rate_jitter_hz, "rate_jitter_hz")
        return self


class Episode(BaseModel):
    model_config = _STRICT
    duration_s: float = Field(..., gt=0, le=3600)
    #: The episode ends early when the robot falls (the fall criteria of the robot profile).
    end_on_fall: bool = True
    #: The episode also ends when a step's reward is below this (None: never).
    min_reward: Optional[float] = None


class DeadZone(BaseModel):
    model_config = _STRICT
    #: A drawn command component whose magnitude is at most this becomes 0.
    x_mps: float = Field(0.0, ge=0)
    y_mps: float = Field(0.0, ge=0)
    yaw_radps: float = Field(0.0, ge=0)


class Commands(BaseModel):
    model_config = _STRICT
    #: Steps a command lasts before the next is drawn, uniform over the integers of this range.
    window_steps: tuple[int, int]
    #: Categories drawn uniformly (or with ``category_weights``); each sets the other components to 0.
    categories: tuple[Literal[CATEGORIES], ...] = Field(..., min_length=1)  # type: ignore[valid-type]
    #: Relative chance of each category, in the order of ``categories`` (None: all equal).
    category_weights: Optional[tuple[float, ...]] = None
    x_mps: Range
    y_mps: Range
    yaw_radps: Range
    #: Components drawn this close to 0 are set to 0 (none by default).
    dead_zone: DeadZone = DeadZone()

    @field_validator("window_steps")
    @classmethod
    def _window(cls, v):
        if v[0] < 1:
            raise ValueError("a command lasts at least 1 step")
        return _ordered(v)

    @field_validator("x_mps", "y_mps", "yaw_radps")
    @classmethod
    def _range(cls, v):
        return _ordered(v)

    @field_validator("categories")
    @classmethod
    def _unique(cls, v):
        twice = sorted({c for c in v if v.count(c) > 1})
        if twice:
            raise ValueError(f"category given twice: {', '.join(twice)}")
        return v

    @model_validator(mode="after")
    def _weights(self):
        w = self.category_weights
        if w is not None and (len(w) != len(self.categories) or min(w) < 0 or sum(w) <= 0):
            raise ValueError(f"category_weights: expected {len(self.categories)} non-negative numbers "
                             "(one per category) that do not all vanish")
        return self


class Pushes(BaseModel):
    model_config = _STRICT
    #: Chance that a push starts at a step with no push under way.
    probability_per_step: float = Field(..., ge=0, le=1)
    #: Force magnitude (N), uniform.
    force_n: Range
    #: Duration (s), uniform over the whole numbers of control steps it spans.
    duration_s: Range
    #: ``horizontal``: direction uniform in the ground plane; ``sphere``: uniform in 3-D.
    direction: Literal["horizontal", "sphere"]

    @field_validator("force_n", "duration_s")
    @classmethod
    def _range(cls, v):
        if v[0] < 0:
            raise ValueError("must not be negative")
        return _ordered(v)


class DomainRandomization(BaseModel):
    model_config = _STRICT
    #: Scale of every geom's sliding friction, uniform.
    friction_range: Range = (1.0, 1.0)
    #: Scale of every body's mass, uniform.
    mass_scale_range: Range = (1.0, 1.0)
    #: Scale of every joint's damping, uniform.
    damping_scale_range: Range = (1.0, 1.0)
    #: Offset of the base's centre of mass along each axis (m), uniform in ``[-v, v]``.
    com_offset_m: float = Field(0.0, ge=0)
    #: Extra delay of the action (control steps), uniform over the integers.
    delay_steps_range: tuple[int, int] = (0, 0)
    #: Mass scale, damping scale and centre-of-mass offset drawn for every body (dof) on its
    #: own, the offset on every body; false: one draw for all, the offset on the base only.
    per_body: bool = False
    #: Delay (s) of the drive's command, uniform over the whole physics steps of the range.
    torque_delay_s: Range = (0.0, 0.0)
    #: Scale of every motor's torque (one draw for all motors), uniform.
    motor_strength_range: Range = (1.0, 1.0)
    #: Scale of the PD gains kp and kd (one draw), uniform.
    pd_gain_scale_range: Range = (1.0, 1.0)
    #: Roll and pitch of the floor (rad), each uniform in ``[-v, v]``.
    floor_tilt_rad: float = Field(0.0, ge=0, le=0.5)
    #: Scale of the contact time constant (solref) of the feet geoms, uniform.
    contact_stiffness_scale_range: Range = (1.0, 1.0)
    #: Scale of the stiffness of every joint spring (one draw for all), uniform.
    spring_scale_range: Range = (1.0, 1.0)
    #: Offset of each joint encoder for the episode (rad), uniform in ``[-v, v]``.
    encoder_offset_rad: float = Field(0.0, ge=0)

    @field_validator("friction_range", "mass_scale_range", "damping_scale_range", "motor_strength_range",
                     "pd_gain_scale_range", "contact_stiffness_scale_range", "spring_scale_range")
    @classmethod
    def _scale(cls, v):
        if v[0] <= 0:
            raise ValueError("a scale must be positive")
        return _ordered(v)

    @field_validator("torque_delay_s")
    @classmethod
    def _seconds(cls, v):
        if v[0] < 0:
            raise ValueError("a delay must not be negative")
        return _ordered(v)

    @field_validator("delay_steps_range")
    @classmethod
    def _delay(cls, v):
        if v[0] < 0:
            raise ValueError("a delay must not be negative")
        return _ordered(v)


class ObservationNoise(BaseModel):
    """Gaussian noise added to every observation (standard deviations)."""

    model_config = _STRICT
    #: Base orientation: a rotation by three angles (rad), world frame.
    orientation_rad: float = Field(0.0, ge=0)
    angular_velocity_radps: float = Field(0.0, ge=0)
    joint_position_rad: float = Field(0.0, ge=0)
    joint_velocity_radps: float = Field(0.0, ge=0)


class InitialState(BaseModel):
    """How each episode's first state differs from the standing pose."""

    model_config = _STRICT
    #: The base's heading (rad), uniform in the range.
    heading_rad: Range = (0.0, 0.0)
    #: Gaussian noise on the actuated joints' angles (rad, standard deviation).
    joint_position_noise_rad: float = Field(0.0, ge=0)

    @field_validator("heading_rad")
    @classmethod
    def _range(cls, v):
        return _ordered(v)


class Clock(BaseModel):
    """A periodic gait clock: the clock reward's swing and stance phases, and the policy's clock inputs."""

    model_config = _STRICT
    cycle_time_s: float = Field(..., gt=0, le=10)
    #: Share of the cycle each foot swings.
    swing_ratio: float = Field(0.5, gt=0, lt=1)
    #: Phase offset of the left and right foot (cycles).
    period_shifts: tuple[float, float] = (0.0, 0.5)
    #: Each episode starts at a uniformly drawn phase (else at 0).
    random_phase: bool = True


class RobotRanges(BaseModel):
    """A robot's own randomization ranges, where the recipe's were sized for another robot."""

    model_config = _STRICT
    #: Why the robot's ranges differ (docs/train.md quotes it).
    reason: str = Field(..., min_length=1)
    #: Fields of ``domain_randomization`` that replace the recipe's for this robot.
    domain_randomization: dict[str, object] = Field(..., min_length=1)

    @field_validator("domain_randomization")
    @classmethod
    def _fields(cls, v):
        DomainRandomization(**v)     # each field as domain_randomization checks it, unknown ones refused
        return v


class Recipe(BaseModel):
    """A training recipe (docs/reward.md lists every field)."""

    model_config = _STRICT
    schema_version: Literal[1] = 1
    #: Marks the file as a recipe (``sawbench validate`` tells files apart by it).
    kind: Literal["recipe"]
    name: str = Field(..., min_length=1)
    description: str = ""
    #: The reward the recipe trains with: a shipped spec's name or a RewardSpec file.
    reward: str = "single_contact"
    control: Control
    episode: Episode
    commands: Commands
    pushes: Pushes
    domain_randomization: DomainRandomization = DomainRandomization()
    observation_noise: ObservationNoise = ObservationNoise()
    initial_state: InitialState = InitialState()
    #: A periodic gait clock (the clock baseline); None: no clock (the paper's controller).
    clock: Optional[Clock] = None
    #: Per robot profile name: randomization ranges that replace the recipe's for that robot
    #: (:meth:`for_robot`); robots not named train with the recipe's.
    robots: dict[str, RobotRanges] = {}

    def _merged(self, robot: str) -> DomainRandomization:
        return DomainRandomization(**{**self.domain_randomization.model_dump(),
                                      **self.robots[robot].domain_randomization})

    def for_robot(self, robot: str) -> "Recipe":
        """This recipe as ``robot`` (a profile name, e.g. ``default_biped``) trains with it: its
        ``robots`` entry's randomization ranges in place of the recipe's (the recipe itself when
        it names none for the robot)."""
        if robot not in self.robots:
            return self
        return self.model_copy(update={"domain_randomization": self._merged(robot)})

    @model_validator(mode="after")
    def _durations_fit_steps(self):
        dt = self.control.dt_s
        lo, hi = push_duration_steps(self.pushes, dt)
        if hi < 1 or lo > hi:
            raise ValueError(f"pushes.duration_s {list(self.pushes.duration_s)} holds no whole number of "
                             f"{dt} s control steps")
        return self


def push_duration_steps(pushes: Pushes, dt: float) -> tuple[int, int]:
    """The whole numbers of control steps a push may last (at least 1)."""
    lo, hi = pushes.duration_s
    return max(1, math.ceil(lo / dt - 1e-9)), math.floor(hi / dt + 1e-9)


def load_recipe(path: str | Path) -> Recipe:
    """Read a recipe YAML file; problems raise ``ValidationError`` naming file:line:field."""
    data, lines = load_yaml(path)
    return validate_document(Recipe, data, str(path), lines, "training recipe")


def shipped_recipe(name: str) -> Recipe:
    """One of the recipes shipped with sawbench (:data:`RECIPE_NAMES`)."""
    if name not in RECIPE_NAMES:
        raise LookupFailed("recipe", name, RECIPE_NAMES)
    with resources.as_file(resources.files("sawbench") / "_recipes" / f"{name}.yaml") as p:
        return load_recipe(p)
