"""The one name -> object table: controllers and robots by name, ``module:attr`` string or spec file.

Controllers: :func:`resolve_controller` accepts

1. a controller spec YAML file, paths inside it relative to the file; its ``kind`` is
   ``python`` (a factory) or one of :func:`sawbench.sim.adapters.controller_kinds`:
   the built-in ``roadrunner-lstm`` and ``policy`` plus the kinds other packages add
   through the ``sawbench.controller_kinds`` entry points;
2. a ``package.module:attr`` string, where ``attr`` is a controller class or factory;
3. a name: first the robot profile's own ``controllers`` (``default`` means the
   profile's ``default_controller``), then :data:`CONTROLLERS`, then the
   ``sawbench.controllers`` entry points.

A class or factory is called with the spec's keyword arguments, plus ``robot`` (the
:class:`~sawbench.sim.robot.SimRobot`) when its signature accepts it.

Robots: ``sawbench/robots/<name>/profile.yaml`` and the ``sawbench.robots`` entry points
(a path to a profile YAML, or a callable returning a profile or a path), found through
:mod:`sawbench.sim.specpaths` and read by :func:`sawbench.sim.profile.resolve_profile`.
"""
from __future__ import annotations

import importlib
import inspect
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import LookupFailed, ValidationError
from ..yamlio import load_yaml
from .adapters import KIND_GROUP, controller_kinds, kind_builder
from .controller import Controller
from .profile import RobotProfile, load_profile, profile_from_entry_point, resolve_profile
from .specpaths import ROBOT_GROUP, entry_points, resolve_path, robot_names, shipped_profiles

if TYPE_CHECKING:  # pragma: no cover
    from .robot import SimRobot

#: Controllers registered in code: name -> "module:attr", a spec path, or a factory.
CONTROLLERS: dict[str, Any] = {}

CONTROLLER_GROUP = "sawbench.controllers"


def register_controller(name: str, target: Any) -> None:
    """Register a controller under ``name`` (a factory, ``module:attr`` string or spec path)."""
    CONTROLLERS[name] = target


_entry_points = entry_points


def load_attr(target: str) -> Any:
    """Import ``package.module:attr`` (attr may be dotted)."""
    module_name, _, attr = target.partition(":")
    if not module_name or not attr:
        raise ValidationError(f"{target!r}: expected 'package.module:attr'")
    try:
        obj = importlib.import_module(module_name)
    except ImportError as exc:
        raise LookupFailed("controller module", module_name, [f"(import failed: {exc})"]) from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            names = [n for n in dir(obj) if not n.startswith("_")]
            raise LookupFailed(f"attribute of {module_name}", attr, names) from None
    return obj


def _instantiate(obj: Any, robot: "SimRobot", kwargs: dict, what: str) -> Controller:
    if isinstance(obj, Controller) and not inspect.isclass(obj):
        controller = obj
    elif callable(obj):
        try:
            params = inspect.signature(obj).parameters
        except (TypeError, ValueError):
            params = {}
        if "robot" in params and "robot" not in kwargs:
            kwargs = {**kwargs, "robot": robot}
        try:
            bound = inspect.signature(obj).bind(**kwargs) if params else None
        except TypeError as exc:
            raise ValidationError(f"{what}: cannot be called with {sorted(kwargs) or 'no arguments'}: {exc}") from None
        del bound
        controller = obj(**kwargs)
    else:
        raise ValidationError(f"{what}: {obj!r} is neither a controller nor a factory of one")
    if not isinstance(controller, Controller):
        raise ValidationError(f"{what}: built {type(controller).__name__}, which lacks the controller "
                              "interface (rate_hz, reset(model, seed), act(obs, command))")
    return controller


def load_controller_spec(path: str | Path, robot: "SimRobot") -> Controller:
    """Build the controller a spec YAML describes, by its ``kind``."""
    path = Path(path).resolve()
    data, lines = load_yaml(path)
    if not isinstance(data, dict) or "kind" not in data:
        raise ValidationError(f"{path}: a controller spec needs a 'kind' ({', '.join(kind_names())})")
    kind = data["kind"]
    if kind == "python":
        factory = data.get("factory")
        extra = set(data) - {"kind", "factory", "kwargs", "description"}
        if not isinstance(factory, str) or extra:
            raise ValidationError(f"{path}: kind python takes 'factory: package.module:attr' and optional "
                                  f"'kwargs'" + (f"; unknown fields: {sorted(extra)}" if extra else ""))
        return _instantiate(load_attr(factory), robot, dict(data.get("kwargs") or {}), str(path))
    builder = kind_builder(kind) if isinstance(kind, str) else None
    if builder is None:
        line = lines.line_of(("kind",))
        raise ValidationError(f"{path}:{line}: kind: expected one of {', '.join(kind_names())}, got {kind!r} "
                              f"(packages add kinds through the {KIND_GROUP} entry points)")
    controller = builder(data, path, lines, robot)
    if not isinstance(controller, Controller):
        raise ValidationError(f"{path}: kind {kind!r} built {type(controller).__name__}, which lacks the controller "
                              "interface (rate_hz, reset(model, seed), act(obs, command))")
    return controller


def kind_names() -> list[str]:
    """Every controller spec ``kind`` :func:`load_controller_spec` accepts."""
    return sorted(set(controller_kinds()) | {"python"})


def _looks_like_attr(text: str) -> bool:
    head, sep, tail = text.partition(":")
    return bool(sep) and bool(tail) and "/" not in head and "\\" not in head and len(head) > 1


def controller_names(robot: "SimRobot | None" = None) -> list[str]:
    """Every name :func:`resolve_controller` accepts for ``robot``."""
    names = set(CONTROLLERS) | set(_entry_points(CONTROLLER_GROUP))
    if robot is not None:
        names |= set(robot.profile.controllers)
        if robot.profile.default_controller:
            names.add("default")
    return sorted(names)


def _from_target(target: Any, robot: "SimRobot", base_dir: Path, what: str) -> Controller:
    if isinstance(target, (str, list)) and not (isinstance(target, str) and _looks_like_attr(target)):
        return load_controller_spec(resolve_path(target, base_dir, what), robot)
    if isinstance(target, str):
        return _instantiate(load_attr(target), robot, {}, what)
    return _instantiate(target, robot, {}, what)


def resolve_controller(spec: "str | Path", robot: "SimRobot") -> Controller:
    """A controller for ``robot`` from a spec file, ``module:attr`` string or name."""
    text = str(spec)
    path = Path(text)
    if path.suffix in (".yaml", ".yml") or path.is_file():
        return load_controller_spec(path, robot)
    if _looks_like_attr(text):
        return _instantiate(load_attr(text), robot, {}, text)
    profile = robot.profile
    name = profile.default_controller if text == "default" and profile.default_controller else text
    if name in profile.controllers:
        return _from_target(profile.controllers[name], robot, profile.base_dir,
                            f"robot {profile.name!r} controller {name!r}")
    if text in CONTROLLERS:
        return _from_target(CONTROLLERS[text], robot, Path.cwd(), f"controller {text!r}")
    eps = _entry_points(CONTROLLER_GROUP)
    if text in eps:
        return _instantiate(eps[text].load(), robot, {}, f"entry point {text!r}")
    raise LookupFailed(f"controller for robot {profile.name!r}", text, controller_names(robot))


def robot_entry_point(name: str) -> "RobotProfile | None":
    """The profile an entry point named ``name`` provides, or None if there is none."""
    return profile_from_entry_point(name)


def iter_shipped_controllers() -> list[tuple[str, str]]:
    """(robot name, controller name) for every controller a shipped profile lists."""
    out = []
    for robot, path in shipped_profiles().items():
        profile = load_profile(path)
        out.extend((robot, c) for c in profile.controllers)
    return out


__all__ = ["CONTROLLERS", "CONTROLLER_GROUP", "KIND_GROUP", "ROBOT_GROUP", "register_controller",
           "resolve_controller", "resolve_profile", "controller_names", "kind_names", "robot_names",
           "robot_entry_point", "load_attr", "load_controller_spec", "iter_shipped_controllers"]
