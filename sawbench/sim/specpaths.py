"""Where specs are found: path candidates, ``${VAR}`` expansion, shipped and installed robots.

A leaf module (it imports nothing of ``sawbench.sim``), so the profile, the registry and
the adapters can all use it without importing one another lazily.

- :func:`resolve_path`: the first existing file of a list of candidates (``${VAR}``
  expanded, relative to the spec's folder);
- :func:`shipped_profiles`: ``sawbench/robots/<name>/profile.yaml``;
- :func:`robot_entry_points`: the ``sawbench.robots`` entry points of installed packages;
- :func:`robot_names`: both together.
"""
from __future__ import annotations

import os
import re
from importlib import metadata
from pathlib import Path
from typing import Union

from ..errors import ValidationError

#: Folder of the robots shipped with sawbench (one sub-folder with a ``profile.yaml`` each).
ROBOTS_DIR = Path(__file__).resolve().parents[1] / "robots"
#: Entry-point group of robot profiles provided by other packages.
ROBOT_GROUP = "sawbench.robots"

#: A path, or candidates of which the first existing one is used.
PathCandidates = Union[str, list[str]]

_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


def expand_vars(text: str) -> tuple[str, list[str]]:
    """Expand ``${VAR}``; return the text and the names of variables that are not set."""
    missing: list[str] = []

    def sub(m: re.Match) -> str:
        value = os.environ.get(m.group(1))
        if value is None:
            missing.append(m.group(1))
            return m.group(0)
        return value

    return _VAR.sub(sub, text), missing


def resolve_path(candidates: PathCandidates, base_dir: Path, what: str) -> Path:
    """First existing path among ``candidates`` (env vars expanded, relative to ``base_dir``).

    Raises :class:`ValidationError` listing every candidate tried and any unset variable.
    """
    items = [candidates] if isinstance(candidates, str) else list(candidates)
    tried, unset = [], []
    for item in items:
        text, missing = expand_vars(item)
        if missing:
            unset.extend(missing)
            tried.append(f"{item} (unset: {', '.join(missing)})")
            continue
        path = Path(text).expanduser()
        if not path.is_absolute():
            path = base_dir / path
        if path.exists():
            return path.resolve()
        tried.append(f"{path} (not found)")
    hint = ""
    if unset:
        names = sorted(set(unset))
        hint = f"; set {' / '.join(names)} (see docs/robots.md)"
    raise ValidationError(f"{what}: no such file{hint}", tried)


def entry_points(group: str) -> dict[str, metadata.EntryPoint]:
    """The entry points of ``group`` of every installed distribution, by name."""
    return {ep.name: ep for ep in metadata.entry_points(group=group)}


def shipped_profiles() -> dict[str, Path]:
    """Profiles shipped with sawbench: ``sawbench/robots/<name>/profile.yaml``."""
    return {p.parent.name: p for p in sorted(ROBOTS_DIR.glob("*/profile.yaml"))}


def robot_entry_points() -> dict[str, metadata.EntryPoint]:
    """The ``sawbench.robots`` entry points (a profile YAML path, or a callable returning a profile or path)."""
    return entry_points(ROBOT_GROUP)


def robot_names() -> list[str]:
    """Shipped profile names plus ``sawbench.robots`` entry points."""
    return sorted(set(shipped_profiles()) | set(robot_entry_points()))
