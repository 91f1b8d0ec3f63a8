"""YAML reading that remembers where every value came from, for error messages.

pydantic reports a failing field as a path such as ``("forces", 2, "force_n")``;
:func:`load_yaml` returns a :class:`LineMap` that turns such a path back into the line
of the YAML file, so every problem can be reported as ``file:line: field: message``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import ValidationError


@dataclass
class LineMap:
    """Maps a path of keys/indices in a YAML document to its 1-based line number."""

    lines: dict[tuple, int] = field(default_factory=dict)

    def line_of(self, loc: tuple) -> int | None:
        """Line of ``loc``, or of its closest ancestor that exists in the document."""
        loc = tuple(loc)
        while loc:
            if loc in self.lines:
                return self.lines[loc]
            loc = loc[:-1]
        return self.lines.get((), None)


def _walk(node: yaml.Node, path: tuple, out: dict[tuple, int]) -> None:
    out.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = key_node.value
            out[path + (key,)] = key_node.start_mark.line + 1
            _walk(value_node, path + (key,), out)
            out[path + (key,)] = key_node.start_mark.line + 1
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _walk(item, path + (i,), out)


def load_yaml(path: str | Path) -> tuple[Any, LineMap]:
    """Parse a YAML file; return its data and a :class:`LineMap`.

    Raises :class:`ValidationError` naming the file and line for syntax errors and
    for a missing or unreadable file.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValidationError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValidationError(f"{path}: cannot read: {exc}") from None
    return parse_yaml(text, str(path))


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (instead of last-wins)."""

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} is given twice (first on line {seen[key]})", key_node.start_mark)
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def parse_yaml(text: str, name: str = "<string>") -> tuple[Any, LineMap]:
    """Parse YAML text (``name`` is used in messages); see :func:`load_yaml`."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        context = getattr(exc, "context_mark", None)
        problem = getattr(exc, "problem", None) or str(exc)
        if context is not None and getattr(exc, "context", None):
            # e.g. an unclosed bracket: the line where it was opened is the useful one
            problem = f"{exc.context} on line {context.line + 1}: {problem}"
            if mark is not None:
                problem += f" (line {mark.line + 1})"
            mark = context
        where = f"{name}:{mark.line + 1}" if mark is not None else name
        raise ValidationError(f"{where}: YAML syntax error: {problem}") from None
    lines: dict[tuple, int] = {}
    if node is not None:
        _walk(node, (), lines)
    return data, LineMap(lines)


def format_pydantic_errors(exc: Any, name: str, line_map: LineMap | None, prefix: tuple = ()) -> list[str]:
    """Turn a pydantic ``ValidationError`` into ``file:line: field: message`` lines."""
    problems = []
    for err in exc.errors():
        loc = prefix + tuple(x for x in err["loc"] if not (isinstance(x, str) and x in _TAGS))
        line = line_map.line_of(loc) if line_map else None
        where = f"{name}:{line}" if line else name
        dotted = ".".join(str(x) for x in loc) or "(top level)"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown field (check the spelling; `sawbench schema` lists the valid fields)"
        elif err["type"] == "missing":
            msg = "required field is missing"
        msg = msg.removeprefix("Value error, ")
        problems.append(f"{where}: {dotted}: {msg}")
    return problems


# Discriminator tags pydantic inserts in error locations of tagged unions.
_TAGS = {"push", "rotation", "velocity", "energy"}


def validate_document(model: Any, data: Any, name: str, line_map: LineMap | None, what: str) -> Any:
    """Validate parsed YAML ``data`` against pydantic ``model``; errors name the file and line.

    ``what`` names the kind of document in messages ("robot profile", "log format", ...).
    """
    import pydantic

    if not isinstance(data, dict):
        raise ValidationError(f"{name}: expected a mapping of {what} fields, got {type(data).__name__}")
    try:
        return model.model_validate(data)
    except pydantic.ValidationError as exc:
        problems = format_pydantic_errors(exc, name, line_map)
        raise ValidationError(f"{name}: invalid {what} ({len(problems)} problem(s))", problems) from None
