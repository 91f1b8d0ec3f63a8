"""Seeded per-trial variation of the simulated robot and world.

A :class:`Variation` is drawn once per trial from a protocol's ``sim`` ranges with
``numpy.random.default_rng(seed)`` and applied by :class:`~sawbench.sim.robot.SimRobot`:
floor and robot friction scale, link mass scale, extra actuation delay, and the standard
deviation of Gaussian noise added to the standing pose's joint positions at reset. The
values are stored with the trial's record (:meth:`Variation.as_dict`) so a trial can be
re-run exactly.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Optional

import numpy as np


@dataclass(frozen=True)
class Variation:
    """The variation applied to one trial (neutral values change nothing)."""

    seed: int = 0
    friction_scale: float = 1.0
    mass_scale: float = 1.0
    delay_steps: int = 0          # added to the profile's actuation delay
    init_qpos_noise: float = 0.0  # std of joint-position noise at reset (rad or m)

    @classmethod
    def draw(cls, settings: Any, seed: int) -> "Variation":
        """Draw a variation from ``settings`` (a protocol ``SimSettings`` or a dict).

        Missing ranges mean no variation of that kind. The order of the draws is fixed
        (friction, mass, delay), so adding a field later does not change earlier ones.
        """
        def get(name, default):
            if settings is None:
                return default
            if isinstance(settings, dict):
                return settings.get(name, default)
            return getattr(settings, name, default)

        rng = np.random.default_rng(seed)
        f_lo, f_hi = get("friction_range", (1.0, 1.0))
        m_lo, m_hi = get("mass_scale_range", (1.0, 1.0))
        d_lo, d_hi = get("delay_steps_range", (0, 0))
        friction = float(rng.uniform(f_lo, f_hi))
        mass = float(rng.uniform(m_lo, m_hi))
        delay = int(rng.integers(int(d_lo), int(d_hi) + 1))
        return cls(seed=int(seed), friction_scale=friction, mass_scale=mass, delay_steps=delay,
                   init_qpos_noise=float(get("init_qpos_noise", 0.0)))

    @classmethod
    def from_dict(cls, values: Optional[dict]) -> "Variation":
        """Rebuild a stored variation (the inverse of :meth:`as_dict`)."""
        return cls(**(values or {}))

    def as_dict(self) -> dict:
        """Plain values for storing with the record."""
        return asdict(self)

    @property
    def is_neutral(self) -> bool:
        """True when applying this variation changes nothing."""
        return (self.friction_scale == 1.0 and self.mass_scale == 1.0 and self.delay_steps == 0
                and self.init_qpos_noise == 0.0)
