"""The physics under the lock-step engine: B trials of one robot, and the seam for accelerators.

The lock-step engine (:mod:`sawbench.sim.lockstep`) talks to the physics through
:class:`PhysicsBatch`, four operations on numbered slots:

- ``start(slot, variation)``: reset one slot for a new trial with its seeded variation
  (friction, masses, delay) and give back the slot's :class:`~sawbench.sim.robot.SimRobot`;
- ``select(slot)``: make that slot's world the one the next steps and readings use;
- stepping with the controls a target implies and reading the state go through the
  slot's robot (``robot.step(targets, n)`` runs the drive law and ``mj_step``; the
  readings of :class:`~sawbench.sim.readout.RobotReadout`).

:class:`MujocoBatch` implements it for MuJoCo on the CPU: one ``MjModel`` shared by every
slot (Digit's model is 113 MB, mostly mesh bounding-volume trees, so B = 64 copies would
not fit in a worker's memory) and one ``MjData`` per slot. A trial's variation changes a
few small arrays of the model (friction, masses, inertias and the constants MuJoCo
derives from them); the batch keeps each slot's copy of those arrays and writes them back
when it selects the slot (``varied_fields``, found by applying a test variation and
comparing every array of the model; those only rendering reads are left), so each slot
steps on exactly the physics a lone trial would have.

An accelerator backend (MJX, MuJoCo Warp) would implement the same operations on device
arrays: ``start`` as a reset of rows of a batched ``Data`` (and of the varied model
fields, which MJX takes per row through ``vmap`` over a batched ``Model``), the steps of
all slots of a control period as one ``vmap``-ed ``step`` with the drive law evaluated on
``(B, actuators)`` arrays (:mod:`sawbench.sim.drives` computes its law on arrays with
leading dimensions already), and the readings as one transfer of ``qpos``, ``qvel``,
``xpos``, ``xquat`` and the contacts per control period for the procedures, which stay on
the host. None is shipped: there is no accelerator to test one on.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Optional, Protocol

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .robot import SimRobot
    from .variation import Variation

#: Model arrays a variation changes that only rendering reads (cameras and lights following the
#: centre of mass): not swapped between slots.
_RENDER_PREFIXES = ("cam_", "light_")
#: Model arrays never changed by a variation (large: meshes, their trees, textures, names).
_FIXED_PREFIXES = ("mesh_", "bvh_", "tex_", "hfield_", "skin_", "flex", "oct_", "name", "paths", "text_", "plugin")


class PhysicsBatch(Protocol):
    """What the lock-step engine needs from the physics (see the module docstring)."""

    def add_slot(self) -> int:
        """A new slot; returns its number."""

    def start(self, slot: int, variation: "Variation") -> "SimRobot":
        """Reset ``slot`` for a trial with ``variation``; its robot."""

    def select(self, slot: int) -> None:
        """Make ``slot``'s world the current one."""


def varied_fields(robot: "SimRobot") -> list[str]:
    """Names of the model arrays that a trial's variation changes on ``robot``'s model.

    Found by applying a friction and mass variation and comparing every array (except
    the large ones no variation touches), then restoring the robot's variation.
    """
    from .variation import Variation

    m = robot.model
    names = [n for n in dir(m) if not n.startswith("_") and not n.startswith(_FIXED_PREFIXES)]
    arrays = {}
    for n in names:
        value = getattr(m, n, None)
        if isinstance(value, np.ndarray):
            arrays[n] = value.copy()
    kept = robot.variation
    robot.set_variation(Variation(seed=0, friction_scale=1.07, mass_scale=1.05))
    changed = [n for n, before in arrays.items() if not np.array_equal(getattr(m, n), before, equal_nan=True)]
    robot.set_variation(kept)
    physics = [n for n in changed if not n.startswith(_RENDER_PREFIXES)]
    return sorted(set(physics) | {"geom_friction", "body_mass", "body_inertia"})


class MujocoBatch:
    """:class:`PhysicsBatch` on CPU MuJoCo: the model of ``robot`` shared, an ``MjData`` per slot."""

    def __init__(self, robot: "SimRobot"):
        self.base = robot
        self.model = robot.model
        self.fields = varied_fields(robot)
        self.robots: list["SimRobot"] = []
        self._variants: list[Optional[list[np.ndarray]]] = []
        self._targets = [getattr(self.model, n) for n in self.fields]
        self.current: Optional[int] = None

    def add_slot(self) -> int:
        self.robots.append(self.base.sibling())
        self._variants.append(None)
        return len(self.robots) - 1

    def start(self, slot: int, variation: "Variation") -> "SimRobot":
        robot = self.robots[slot]
        robot.set_variation(variation)          # on the shared model, as a lone trial's robot
        self._variants[slot] = [a.copy() for a in self._targets]
        self.current = slot
        return robot

    def select(self, slot: int) -> None:
        if slot == self.current:
            return
        for target, value in zip(self._targets, self._variants[slot]):
            np.copyto(target, value)
        self.current = slot
