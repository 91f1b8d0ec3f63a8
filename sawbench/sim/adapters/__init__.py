"""Controller adapters: how a controller spec file of each ``kind`` becomes a controller.

:func:`controller_kinds` is the kind -> builder map the registry
(:func:`sawbench.sim.registry.load_controller_spec`) dispatches on: the built-in kinds
(:data:`BUILTIN_KINDS`) merged with the ``sawbench.controller_kinds`` entry points of
installed packages, so another package adds a kind without editing sawbench. A builder
is called as ``builder(data, path, lines, robot)``: the parsed spec (a dict with at least
``kind``), the spec file's path, its line map (``lines.line_of(("field",))`` gives the
line of a field, for error messages) and the :class:`~sawbench.sim.robot.SimRobot`; it
returns a controller. The built-in names win over an entry point of the same name.
``kind: python`` (a factory named in the spec) is handled by the registry itself.
"""
from __future__ import annotations

from importlib import metadata
from typing import Any, Callable

from ...errors import ValidationError

#: Entry-point group of controller kinds provided by other packages.
KIND_GROUP = "sawbench.controller_kinds"

#: The kinds sawbench ships: kind -> ``module:attr`` of the builder (imported on first use).
BUILTIN_KINDS: dict[str, str] = {
    "roadrunner-lstm": "sawbench.sim.adapters.roadrunner:controller_from_spec",
    "policy": "sawbench.sim.adapters.policy_spec:controller_from_spec",
}


def controller_kinds() -> dict[str, "str | metadata.EntryPoint"]:
    """Every spec ``kind`` with a builder: the entry points, then the built-in kinds over them."""
    kinds: dict[str, Any] = {ep.name: ep for ep in metadata.entry_points(group=KIND_GROUP)}
    kinds.update(BUILTIN_KINDS)
    return kinds


def kind_builder(kind: str) -> "Callable[..., Any] | None":
    """The builder of ``kind`` (``builder(data, path, lines, robot)``), or None for an unknown kind."""
    target = controller_kinds().get(kind)
    if target is None:
        return None
    if isinstance(target, str):
        import importlib

        module, _, attr = target.partition(":")
        return getattr(importlib.import_module(module), attr)
    try:
        builder = target.load()
    except Exception as exc:  # a broken third-party package: say which entry point
        raise ValidationError(f"controller kind {kind!r}: entry point {target.value!r} of group "
                              f"{KIND_GROUP} cannot be loaded: {exc}") from None
    if not callable(builder):
        raise ValidationError(f"controller kind {kind!r}: entry point {target.value!r} is not callable")
    return builder
