"""``RewardSpec``: which Table I terms a reward uses, their weights and parameters, as YAML.

The paper's reward ships as ``sawbench/_reward/single_contact.yaml`` (:func:`paper_reward_spec`);
a lab writes a variant by copying it and changing weights or parameters, or by leaving a
term out. :func:`load_reward_spec` reads one with file:line:field errors and
:func:`compute_reward` evaluates it on a :class:`~sawbench.reward.state.RewardState`.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr

from ..errors import LookupFailed
from ..yamlio import load_yaml, validate_document
from . import terms as T
from .state import RewardState, RewardTargets

_STRICT = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
Distance = Literal["one_minus_dot_squared", "angle"]


class _Term(BaseModel):
    model_config = _STRICT
    #: Multiplies the term's value in the total.
    weight: float

    def params(self) -> dict:
        """The term's parameters (every field but the weight)."""
        return {k: v for k, v in self.model_dump().items() if k != "weight"}


class VelocityTerm(_Term):
    scale: float = Field(5.0, gt=0)
    standing_form: Literal["abs", "literal", "square"] = "abs"


class YawTerm(_Term):
    scale: float = Field(300.0, gt=0)
    distance: Distance = "one_minus_dot_squared"


class RollPitchTerm(_Term):
    scale: float = Field(30.0, gt=0)
    distance: Distance = "one_minus_dot_squared"


class ContactTerm(_Term):
    grace_s: float = Field(0.2, ge=0)


class HeightTerm(_Term):
    scale: float = Field(20.0, gt=0)


class AirtimeTerm(_Term):
    offset_s: float = Field(0.4, ge=0)


class FeetOrientationTerm(_Term):
    scale: float = Field(1.0, gt=0)


class FeetPositionTerm(_Term):
    scale: float = Field(3.0, gt=0)
    axes: Literal["x", "y", "z", "xy", "xz", "yz", "xyz"] = "xy"


class ScaleTerm(_Term):
    scale: float = Field(..., gt=0)


class ClockVelocityTerm(_Term):
    scale: float = Field(2.0, gt=0)
    deadzone_mps: float = Field(0.05, ge=0)


class ClockOrientationTerm(_Term):
    scale: float = Field(30.0, gt=0)
    deadzone: float = Field(0.005, ge=0)


class _ClockPhase(_Term):
    swing_ratio: float = Field(0.5, gt=0, lt=1)
    period_shifts: tuple[float, float] = (0.0, 0.5)


class ClockForceVelocityTerm(_ClockPhase):
    scale: float = Field(1.0, gt=0)
    force_scale_n: float = Field(75.0, gt=0)
    transition: float = Field(0.2, ge=0, le=1)


class ClockHeightTerm(_ClockPhase):
    scale: float = Field(40.0, gt=0)
    transition: float = Field(0.7, ge=0, le=1)
    height_m: float = Field(0.1, ge=0)
    max_height_m: float = Field(0.3, ge=0)


class ClockRotationTerm(_Term):
    scale: float = Field(2.0, gt=0)
    as_published: bool = True


class Terms(BaseModel):
    """The terms of a reward; a term left out is not part of it."""

    model_config = _STRICT
    x_velocity: Optional[VelocityTerm] = None
    y_velocity: Optional[VelocityTerm] = None
    yaw_orientation: Optional[YawTerm] = None
    roll_pitch_orientation: Optional[RollPitchTerm] = None
    feet_contact: Optional[ContactTerm] = None
    base_height: Optional[HeightTerm] = None
    feet_airtime: Optional[AirtimeTerm] = None
    feet_orientation: Optional[FeetOrientationTerm] = None
    feet_position: Optional[FeetPositionTerm] = None
    arm: Optional[ScaleTerm] = None
    base_acceleration: Optional[ScaleTerm] = None
    action_difference: Optional[ScaleTerm] = None
    torque: Optional[ScaleTerm] = None
    # the periodic clock baseline (sawbench.reward.clock_terms)
    clock_x_velocity: Optional[ClockVelocityTerm] = None
    clock_y_velocity: Optional[ClockVelocityTerm] = None
    clock_orientation: Optional[ClockOrientationTerm] = None
    clock_left_foot_force_velocity: Optional[ClockForceVelocityTerm] = None
    clock_right_foot_force_velocity: Optional[ClockForceVelocityTerm] = None
    clock_left_foot_height: Optional[ClockHeightTerm] = None
    clock_right_foot_height: Optional[ClockHeightTerm] = None
    clock_left_foot_orientation: Optional[ScaleTerm] = None
    clock_right_foot_orientation: Optional[ScaleTerm] = None
    clock_hip_action: Optional[ScaleTerm] = None
    clock_action_difference: Optional[ScaleTerm] = None
    clock_hip_torque: Optional[ScaleTerm] = None
    clock_base_acceleration: Optional[ScaleTerm] = None
    clock_base_rotation: Optional[ClockRotationTerm] = None


class RewardSpec(BaseModel):
    """A reward as a weighted sum of Table I terms (docs/reward.md lists every field)."""

    model_config = _STRICT
    schema_version: Literal[1] = 1
    #: Marks the file as a reward specification (``sawbench validate`` tells files apart by it).
    kind: Literal["reward"]
    name: str = Field(..., min_length=1)
    description: str = ""
    terms: Terms
    _plan: Optional[list] = PrivateAttr(default=None)

    def used_terms(self) -> dict[str, _Term]:
        """The terms in the reward, in Table I order."""
        return {name: getattr(self.terms, name) for name in Terms.model_fields if getattr(self.terms, name) is not None}


@dataclass(frozen=True)
class RewardResult:
    """Per-term values (unweighted, as Table I defines them), weighted values and their total;
    every array has the state's leading shape."""

    terms: dict[str, np.ndarray]
    weighted: dict[str, np.ndarray]
    total: np.ndarray


def _plan(spec: RewardSpec) -> list:
    """``(name, function, reads targets, weight, parameters)`` of each term, worked out once per spec."""
    plan = spec._plan
    if plan is None:
        plan = [(name, *T.TERMS[name], term.weight, term.params()) for name, term in spec.used_terms().items()]
        spec._plan = plan
    return plan


def compute_reward(spec: RewardSpec, state: RewardState, targets: RewardTargets) -> RewardResult:
    """Evaluate every term of ``spec`` on ``state`` and weight them: ``total = Σ w_i·r_i``."""
    values, weighted = {}, {}
    for name, fn, needs_targets, weight, params in _plan(spec):
        value = fn(state, targets, **params) if needs_targets else fn(state, **params)
        values[name] = np.broadcast_to(value, state.lead_shape).astype(float)
        weighted[name] = weight * values[name]
    total = sum(weighted.values()) if weighted else np.zeros(state.lead_shape)
    return RewardResult(values, weighted, np.asarray(total, dtype=float))


def load_reward_spec(path: str | Path) -> RewardSpec:
    """Read a RewardSpec YAML file; problems raise ``ValidationError`` naming file:line:field."""
    data, lines = load_yaml(path)
    return validate_document(RewardSpec, data, str(path), lines, "reward spec")


#: RewardSpecs shipped with sawbench, by the name a recipe's ``reward`` field may give.
SHIPPED_SPECS = ("single_contact", "periodic_clock")


def resolve_reward_spec(reward: str, relative_to: str | Path | None = None) -> RewardSpec:
    """The RewardSpec a recipe's ``reward`` field names: a shipped one (:data:`SHIPPED_SPECS`)
    or a YAML file, relative to the folder ``relative_to`` (the recipe file's) if not absolute."""
    if reward in SHIPPED_SPECS:
        return shipped_reward_spec(reward)
    if not reward.endswith((".yaml", ".yml")):
        raise LookupFailed("reward spec", reward, SHIPPED_SPECS)
    path = Path(reward)
    if not path.is_absolute() and relative_to is not None:
        base = Path(relative_to)
        path = (base if base.is_dir() else base.parent) / path
    return load_reward_spec(path)


def shipped_reward_spec(name: str) -> RewardSpec:
    """A RewardSpec shipped with sawbench (:data:`SHIPPED_SPECS`): ``single_contact`` (Table I)
    or ``periodic_clock`` (the clock baseline, docs/reward.md)."""
    if name not in SHIPPED_SPECS:
        raise LookupFailed("reward spec", name, SHIPPED_SPECS)
    with resources.as_file(resources.files("sawbench") / "_reward" / f"{name}.yaml") as p:
        return load_reward_spec(p)


def paper_reward_spec() -> RewardSpec:
    """The paper's reward (Table I), from the shipped ``single_contact.yaml``."""
    return shipped_reward_spec("single_contact")


def clock_reward_spec() -> RewardSpec:
    """The periodic clock baseline's reward, from the shipped ``periodic_clock.yaml``."""
    return shipped_reward_spec("periodic_clock")
