"""Named configurations of the default biped's controller.

Configurations of the same control law, registered in the robot profile so the demo
(and any campaign) can compare them:

- ``default``: 0.40 s single support, the tuned gait of ``docs/default-biped.md``, with a
  push-recovery step when a push moves the DCM out of the support polygon;
- ``default-quick``: 0.36 s single support, everything else the same. The shorter steps
  track the commanded speed more closely and cost more motor work per metre
  (measured results in ``docs/default-biped.md``);
- ``default-quick-ankle``: 0.36 s single support and no push-recovery step (a push is
  absorbed with the ankles and hips alone): the demo's second controller, which tracks the
  speed command more closely than ``default`` but withstands smaller forward and backward
  pushes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

from .controller import DefaultBipedController
from .gait import STEP_S


@dataclass(frozen=True)
class Variant:
    """A named controller configuration: keyword arguments of :class:`DefaultBipedController`."""

    name: str
    description: str
    settings: Mapping[str, Any] = field(default_factory=dict)

    def make(self) -> DefaultBipedController:
        """A fresh controller with this configuration."""
        return DefaultBipedController(**dict(self.settings))


#: Single-support duration of the quick variant (s).
QUICK_STEP_S = 0.36

VARIANTS: Mapping[str, Variant] = MappingProxyType({
    "default": Variant("default", f"{STEP_S:.2f} s single support (the tuned gait)"),
    "default-quick": Variant("default-quick", f"{QUICK_STEP_S:.2f} s single support (quicker steps)",
                             {"step_s": QUICK_STEP_S}),
    "default-quick-ankle": Variant("default-quick-ankle", f"{QUICK_STEP_S:.2f} s single support, no push-recovery "
                                   "step (ankles and hips only)", {"step_s": QUICK_STEP_S,
                                                                   "recovery_stepping": False}),
})


def make_variant(name: str) -> DefaultBipedController:
    """A fresh controller of the variant ``name`` (a key of :data:`VARIANTS`)."""
    try:
        return VARIANTS[name].make()
    except KeyError:
        raise KeyError(f"no default-biped controller variant {name!r}; known: {', '.join(VARIANTS)}") from None


def make_quick_controller() -> DefaultBipedController:
    """A fresh ``default-quick`` controller (the factory behind that controller name)."""
    return make_variant("default-quick")


def make_quick_ankle_controller() -> DefaultBipedController:
    """A fresh ``default-quick-ankle`` controller (the factory behind that controller name)."""
    return make_variant("default-quick-ankle")
