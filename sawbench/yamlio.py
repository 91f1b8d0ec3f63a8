"""The one YAML reader of sawbench: bounded, and remembering where every value came from.

pydantic reports a failing field as a path such as ``("forces", 2, "force_n")``;
:func:`load_yaml` returns a :class:`LineMap` that turns such a path back into the line
of the YAML file, so every problem can be reported as ``file:line: field: message``.

Every YAML file the project reads (protocols, campaign.yaml, robot profiles, policy specs,
log formats, the robot registry) goes through :func:`load_yaml`, which refuses, with the
limit named, a file that is not a regular file, is larger than :class:`YamlLimits`
allows, nests deeper than it allows, or whose aliases expand to more values than it
allows (an "alias bomb" of a few hundred bytes can otherwise expand to billions). An
alias that refers to its own anchor (``&a [*a]``) is refused too.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import ValidationError
from .inputs import MIB, read_text


@dataclass(frozen=True)
class YamlLimits:
    """Limits on one YAML document; :data:`DEFAULT_LIMITS` is far beyond any real protocol or profile."""

    #: Size of the file.
    max_bytes: int = 8 * MIB
    #: Nesting of mappings and sequences, counted with aliases expanded.
    max_depth: int = 64
    #: Values (scalars, mappings, sequences) with every alias expanded.
    max_values: int = 500_000


DEFAULT_LIMITS = YamlLimits()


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


def load_yaml(path: str | Path, limits: YamlLimits = DEFAULT_LIMITS) -> tuple[Any, LineMap]:
    """Parse a YAML file; return its data and a :class:`LineMap`.

    Raises :class:`ValidationError` naming the file and line for syntax errors, for a
    missing, unreadable, non-regular or non-UTF-8 file, and for a document over ``limits``.
    """
    text = read_text(path, limits.max_bytes, "YAML file")
    return parse_yaml(text, str(path), limits)


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (instead of last-wins)
    and a document nested deeper than its limits allow, while composing it."""

    limits: YamlLimits = DEFAULT_LIMITS
    _depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > self.limits.max_depth:
                raise _LimitExceeded(f"nested deeper than {self.limits.max_depth} levels (the limit)", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} is given twice (first on line {seen[key]})", key_node.start_mark)
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


#: Longest number a YAML file may hold (Python refuses to read integers of over 4 300 digits).
MAX_NUMBER_CHARS = 100


def _bounded_number(construct):
    def build(loader, node):
        if len(node.value) > MAX_NUMBER_CHARS:
            raise _LimitExceeded(f"a number of {len(node.value):,} characters (more than {MAX_NUMBER_CHARS}, the "
                                 f"limit): {node.value[:20]}…", node.start_mark)
        return construct(loader, node)
    return build


_UniqueKeyLoader.add_constructor("tag:yaml.org,2002:int", _bounded_number(yaml.SafeLoader.construct_yaml_int))
_UniqueKeyLoader.add_constructor("tag:yaml.org,2002:float", _bounded_number(yaml.SafeLoader.construct_yaml_float))


class _LimitExceeded(Exception):
    def __init__(self, what: str, mark=None):
        super().__init__(what)
        self.what, self.mark = what, mark


def _check_expansion(root: yaml.Node, limits: YamlLimits) -> None:
    """Refuse a node graph whose aliases expand beyond ``limits`` or refer to themselves.

    Sizes and depths are computed once per distinct node (aliases share nodes), without
    expanding anything and without recursion.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        kids = [] if isinstance(node, yaml.ScalarNode) else (
            [n for pair in node.value for n in pair] if isinstance(node, yaml.MappingNode) else node.value)
        if children_done:
            active.discard(key)
            size[key] = 1 + sum(size[id(k)] for k in kids)
            depth[key] = 1 + max((depth[id(k)] for k in kids), default=0)
            if size[key] > limits.max_values:
                raise _LimitExceeded(f"its aliases expand to more than {limits.max_values:,} values "
                                     "(the limit; an alias bomb?)", node.start_mark)
            if depth[key] > limits.max_depth:
                raise _LimitExceeded(f"with its aliases expanded it nests deeper than {limits.max_depth} levels (the limit)",
                                     node.start_mark)
            continue
        if key in size:
            continue
        active.add(key)
        stack.append((node, True))
        for k in kids:
            if id(k) in active:
                raise _LimitExceeded("an alias refers to the anchor it lies in (a value that contains itself)",
                                     k.start_mark)
            if id(k) not in size:
                stack.append((k, False))


def parse_yaml(text: str, name: str = "<string>", limits: YamlLimits = DEFAULT_LIMITS) -> tuple[Any, LineMap]:
    """Parse YAML text (``name`` is used in messages); see :func:`load_yaml`."""
    if len(text) > limits.max_bytes:
        raise ValidationError(f"{name}: {len(text):,} characters is larger than the limit for a YAML document "
                              f"({limits.max_bytes:,})")
    loader = None
    try:
        loader = _UniqueKeyLoader(text)
        loader.limits = limits
        node = loader.get_single_node()
        if node is not None:
            _check_expansion(node, limits)
        data = loader.construct_document(node) if node is not None else None
    except _LimitExceeded as exc:
        where = f"{name}:{exc.mark.line + 1}" if exc.mark is not None else name
        raise ValidationError(f"{where}: YAML refused: {exc.what}") from None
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
    finally:
        if loader is not None:
            loader.dispose()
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
