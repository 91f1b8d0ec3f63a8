"""Stable, readable trial and condition ids.

A trial id is ``{test}-{controller}-{condition}-r{repeat}``; the condition part names
the setting in the units of the schedule:

- push: ``+x-79N-200ms`` (direction, force in N, duration in ms)
- rotation: ``0.5rads-5s`` (yaw rate in rad/s, duration in s)
- velocity and energy: ``1mps-0mps-10s`` (vx and vy in m/s, duration in s)

e.g. ``push-baseline-+x-79N-200ms-r3``. A slot of an adaptive push search (simulation
only, see docs/search.md) has no force when it is planned: its condition names the search
(``+x-search-200ms``) and its id ends in the step, ``push-baseline-+x-search-200ms-s03``. Ids depend only on the protocol content and
the controller name, never on the order or the seed, so they stay valid when a
campaign is re-planned in another order.
"""
from __future__ import annotations

import re

CONTROLLER_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.]*$")


def num(x: float) -> str:
    """Compact number: 79.0 -> '79', 98.0665 -> '98.07', -0.5 -> '-0.5'."""
    r = round(float(x), 2)
    return f"{r:g}" if r != int(r) else str(int(r))


def push_condition(direction: str, force_n: float, duration_ms: float) -> str:
    """Condition id of a push: ``+x-79N-200ms``."""
    return f"{direction}-{num(force_n)}N-{num(duration_ms)}ms"


def push_search_condition(direction: str, duration_ms: float) -> str:
    """Condition id of the adaptive search of one direction and duration: ``+x-search-200ms``."""
    return f"{direction}-search-{num(duration_ms)}ms"


def search_trial_id(controller: str, condition: str, step: int) -> str:
    """The trial id of step ``step`` of a push search: ``push-a-+x-search-200ms-s03``."""
    return f"push-{controller}-{condition}-s{step:02d}"


def rotation_condition(omega_rad_s: float, duration_s: float) -> str:
    """Condition id of a rotation: ``0.5rads-5s``."""
    return f"{num(omega_rad_s)}rads-{num(duration_s)}s"


def walk_condition(vx: float, vy: float, duration_s: float) -> str:
    """Condition id of a walk: ``1mps-0mps-10s``."""
    return f"{num(vx)}mps-{num(vy)}mps-{num(duration_s)}s"


def trial_id(test: str, controller: str, condition: str, repeat: int) -> str:
    """The trial id (see the module docstring)."""
    return f"{test}-{controller}-{condition}-r{repeat}"
