"""The sawbench default biped: a self-written Digit-scale MJCF model and its controller.

It makes ``sawbench simulate`` work on a fresh install with nothing downloaded.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from .controller import DefaultBipedController

#: Folder of the model and its robot profile.
ROBOT_DIR = Path(__file__).resolve().parent
MODEL_PATH = ROBOT_DIR / "biped.xml"
PROFILE_PATH = ROBOT_DIR / "profile.yaml"


def make_controller() -> "DefaultBipedController":
    """A fresh :class:`DefaultBipedController` (the factory behind the name ``default``)."""
    from .controller import DefaultBipedController

    return DefaultBipedController()


__all__ = ["MODEL_PATH", "PROFILE_PATH", "ROBOT_DIR", "make_controller"]
