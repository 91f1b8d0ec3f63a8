"""Telling a recipe or reward-spec file from a protocol, for ``sawbench validate``."""
from __future__ import annotations

from pathlib import Path

from ..yamlio import load_yaml


def document_kind(path: str | Path) -> str | None:
    """``"recipe"`` or ``"reward"`` when the file's top-level ``kind`` says so, else ``None``.

    A file that cannot be parsed raises the same ``ValidationError`` as any YAML reader.
    """
    data, _ = load_yaml(path)
    kind = data.get("kind") if isinstance(data, dict) else None
    return kind if kind in ("recipe", "reward") else None
