"""Model-based standing-and-walking controller of the default biped (no learning).

Modules: :mod:`.wbc` whole-body inverse dynamics (weighted least squares with
non-negative contact forces), :mod:`.dcm` foot placement from the divergent component
of motion, :mod:`.gait` phase machine and swing trajectories, :mod:`.controller` the
:class:`DefaultBipedController` that joins them.
"""
from .controller import DefaultBipedController


def make_controller() -> DefaultBipedController:
    """A fresh :class:`DefaultBipedController` (registered as the controller ``default``)."""
    return DefaultBipedController()


__all__ = ["DefaultBipedController", "make_controller"]
