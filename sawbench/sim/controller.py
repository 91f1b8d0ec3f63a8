"""The controller interface: what any standing-and-walking controller provides to sawbench.

A controller is called at its own rate (``rate_hz``). At each call it receives an
:class:`Observation` of the simulated robot and the current :class:`Command` and returns
one target per actuator of the robot profile. What a target means (a joint position
setpoint for a PD drive, or a torque) is stated by the robot profile's ``actuation``
section, not by the controller.

Controllers are resolved by a registered name or a ``"package.module:attr"`` string,
where ``attr`` is a class or factory called with the keyword arguments of the spec.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import mujoco


@dataclass(frozen=True)
class Command:
    """The operator's command: stand (all zero), walk (vx, vy) or turn (yaw rate).

    Velocities are in the robot's heading frame: +x forward, +y left; the yaw rate is
    counter-clockwise positive.
    """

    vx_m_s: float = 0.0
    vy_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0

    @property
    def is_stand(self) -> bool:
        """True for the stand command (every component zero)."""
        return self.vx_m_s == 0.0 and self.vy_m_s == 0.0 and self.yaw_rate_rad_s == 0.0


STAND = Command()


@dataclass(frozen=True)
class Observation:
    """A snapshot of the simulated robot, copied so the controller cannot alter the sim.

    ``qpos``/``qvel`` are MuJoCo's generalized coordinates, ``sensordata`` the model's
    sensors; names are looked up on the model given to :meth:`Controller.reset`.
    """

    time_s: float
    qpos: np.ndarray
    qvel: np.ndarray
    sensordata: np.ndarray


@runtime_checkable
class Controller(Protocol):
    """What sawbench needs from a controller."""

    #: How often :meth:`act` is called, in Hz. The physics rate must be a multiple.
    rate_hz: float

    def reset(self, model: "mujoco.MjModel", seed: int) -> None:
        """Start an episode on ``model`` (treat it as read-only); clear internal state."""

    def act(self, obs: Observation, command: Command) -> np.ndarray:
        """Return one target per actuator of the robot profile, in profile order."""
