"""The optional packages training needs, checked before anything is built."""
from __future__ import annotations

import importlib.util

from ..errors import NotAvailable

#: Import name of each package ``sawbench train`` needs (all in the ``train`` extra).
TRAINING_MODULES = ("torch", "stable_baselines3", "sb3_contrib", "gymnasium", "onnxruntime")


def missing_training_modules() -> list[str]:
    """The packages of :data:`TRAINING_MODULES` that cannot be imported here."""
    missing = []
    for name in TRAINING_MODULES:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):  # a module blocked or half-installed
            found = False
        if not found:
            missing.append(name)
    return missing


def require_training_extras() -> None:
    """Raise :class:`NotAvailable` (naming the ``train`` extra) when a training package is missing."""
    missing = missing_training_modules()
    if missing:
        raise NotAvailable(f"training a policy (missing: {', '.join(missing)})", "train")
