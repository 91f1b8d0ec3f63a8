"""The rope of the impulse applicator, in simulation: a horizontal pull at the rope point.

:class:`RopePull` is the part of :class:`~sawbench.sim.robot.SimRobot` that pulls: the
rope point (the profile's site, or the point on a body at the profile's height in the
standing pose), the force set on it, and the force and moment MuJoCo applies at the
body's centre of mass, re-aimed before every physics step of a push.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from ..errors import SimulationError


class RopePull:
    """Pulling at the rope point of a :class:`~sawbench.sim.robot.SimRobot` (its model, data and indices)."""

    def _rope_offset(self) -> Optional[np.ndarray]:
        """Rope point in the rope body's frame, fixed from the standing pose."""
        if self._rope_site is not None:
            return None
        d, b = self.data, self.rope_body_id
        point = np.array([d.xpos[b, 0], d.xpos[b, 1], self.profile.rope.height_m])
        return d.xmat[b].reshape(3, 3).T @ (point - d.xpos[b])

    def rope_point(self) -> np.ndarray:
        """World xyz of the rope attachment."""
        d = self.data
        if self._rope_site is not None:
            return d.site_xpos[self._rope_site].copy()
        b = self.rope_body_id
        return d.xpos[b] + d.xmat[b].reshape(3, 3) @ self._rope_local

    @property
    def external_force_n(self) -> Optional[np.ndarray]:
        """The world-frame force pulling at the rope point (N), or None when released."""
        return self._force

    def set_external_force(self, force_world_n: Optional[np.ndarray]) -> None:
        """Pull at the rope point with a world-frame force (N); None releases the rope."""
        d = self.data
        if force_world_n is None:
            self._force = None
            d.xfrc_applied[self.rope_body_id] = 0.0
            return
        f = np.asarray(force_world_n, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise SimulationError(f"external force must be 3 finite numbers, got {force_world_n!r}")
        self._force = f
        self._apply_force()

    def _apply_force(self) -> None:
        # xfrc_applied acts at the body's centre of mass; add the moment of the offset.
        # Runs before every physics step of a push: the cross product is written out
        # (the same products and differences as numpy.cross, without its overhead).
        ax, ay, az = (self.rope_point() - self.data.xipos[self.rope_body_id]).tolist()
        f = self._force
        fx, fy, fz = f.tolist()
        row = self._xfrc_row
        row[:3] = f
        row[3] = ay * fz - az * fy
        row[4] = az * fx - ax * fz
        row[5] = ax * fy - ay * fx
