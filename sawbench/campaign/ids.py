"""Stable, readable trial and condition ids.

A trial id is ``{test}-{controller}-{condition}-r{repeat}``; the condition part names
the setting in the units of the schedule:

- push: ``+x-79N-200ms`` (direction, force in N, duration in ms)
- rotation: ``0.5rads-5s`` (yaw rate in rad/s, duration in s)
- velocity and energy: ``1mps-0mps-10s`` (vx and vy in m/s, duration in s)

e.g. ``push-baseline-+x-79N-200ms-r3``. Ids depend only on the protocol content and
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


def rotation_condition(omega_rad_s: float, duration_s: float) -> str:
    """Condition id of a rotation: ``0.5rads-5s``."""
    return f"{num(omega_rad_s)}rads-{num(duration_s)}s"


def walk_condition(vx: float, vy: float, duration_s: float) -> str:
    """Condition id of a walk: ``1mps-0mps-10s``."""
    return f"{num(vx)}mps-{num(vy)}mps-{num(duration_s)}s"


def trial_id(test: str, controller: str, condition: str, repeat: int) -> str:
    """The trial id (see the module docstring)."""
    return f"{test}-{controller}-{condition}-r{repeat}"
