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
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..errors import LookupFailed
from ..yamlio import load_yaml, validate_document

_STRICT = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

#: The five command categories of the paper, in its order.
CATEGORIES = ("standing", "sagittal", "lateral", "rotating_in_place", "omnidirectional")
#: Recipes shipped with sawbench.
RECIPE_NAMES = ("sc", "sc_pp")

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

    @model_validator(mode="after")
    def _pd_faster(self):
        if self.pd_dt_s > self.dt_s:
            raise ValueError(f"pd_dt_s ({self.pd_dt_s}) must not exceed dt_s ({self.dt_s})")
        return self


class Episode(BaseModel):
    model_config = _STRICT
    duration_s: float = Field(..., gt=0, le=3600)
    #: The episode ends early when the robot falls (the fall criteria of the robot profile).
    end_on_fall: bool = True


class Commands(BaseModel):
    model_config = _STRICT
    #: Steps a command lasts before the next is drawn, uniform over the integers of this range.
    window_steps: tuple[int, int]
    #: Categories drawn uniformly; each sets the other components to 0.
    categories: tuple[Literal[CATEGORIES], ...] = Field(..., min_length=1)  # type: ignore[valid-type]
    x_mps: Range
    y_mps: Range
    yaw_radps: Range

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

    @field_validator("friction_range", "mass_scale_range", "damping_scale_range")
    @classmethod
    def _scale(cls, v):
        if v[0] <= 0:
            raise ValueError("a scale must be positive")
        return _ordered(v)

    @field_validator("delay_steps_range")
    @classmethod
    def _delay(cls, v):
        if v[0] < 0:
            raise ValueError("a delay must not be negative")
        return _ordered(v)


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
