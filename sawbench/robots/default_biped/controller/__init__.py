"""Model-based standing-and-walking controller of the default biped (no learning).

Modules: :mod:`.wbc` whole-body inverse dynamics (weighted least squares with
non-negative contact forces), :mod:`.dcm` foot placement from the divergent component
of motion, :mod:`.gait` phase machine and swing trajectories, :mod:`.controller` the
:class:`DefaultBipedController` that joins them, :mod:`.variants` its named configurations
(``default``, ``default-quick`` and ``default-quick-ankle``).
"""
from .controller import DefaultBipedController
from .variants import VARIANTS, make_quick_ankle_controller, make_quick_controller, make_variant


def make_controller() -> DefaultBipedController:
    """A fresh :class:`DefaultBipedController` (registered as the controller ``default``)."""
    return DefaultBipedController()


__all__ = ["DefaultBipedController", "VARIANTS", "make_controller", "make_quick_ankle_controller",
           "make_quick_controller", "make_variant"]
