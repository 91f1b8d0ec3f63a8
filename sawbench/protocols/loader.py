"""Loading, hashing and upgrading protocol files."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import pydantic

from ..errors import ValidationError
from ..yamlio import LineMap, format_pydantic_errors, load_yaml, parse_yaml
from .models import PROTOCOL_SCHEMA_VERSION, PROTOCOL_TYPES, Protocol

_ADAPTER = pydantic.TypeAdapter(Protocol)


def _upgrade(data: dict, name: str) -> dict:
    """Upgrade older protocol documents to the current schema (none exist yet)."""
    version = data.get("schema_version", PROTOCOL_SCHEMA_VERSION)
    if not isinstance(version, int):
        raise ValidationError(f"{name}: schema_version: expected an integer, got {version!r}")
    if version > PROTOCOL_SCHEMA_VERSION:
        raise ValidationError(
            f"{name}: schema_version {version} is newer than this sawbench understands "
            f"({PROTOCOL_SCHEMA_VERSION}); upgrade sawbench")
    return data


def protocol_from_data(data: Any, name: str, line_map: LineMap | None = None) -> Protocol:
    """Validate already-parsed protocol data; errors name ``name`` and the line."""
    if not isinstance(data, dict):
        raise ValidationError(f"{name}: expected a mapping of protocol fields, got {type(data).__name__}")
    test = data.get("test")
    if test not in PROTOCOL_TYPES:
        line = line_map.line_of(("test",)) if line_map else None
        where = f"{name}:{line}" if line else name
        raise ValidationError(f"{where}: test: expected one of {', '.join(PROTOCOL_TYPES)}, got {test!r}")
    data = _upgrade(data, name)
    try:
        return _ADAPTER.validate_python(data)
    except pydantic.ValidationError as exc:
        problems = format_pydantic_errors(exc, name, line_map)
        raise ValidationError(f"{name}: invalid {test} protocol ({len(problems)} problem(s))", problems) from None


def load_protocol(path: str | Path) -> Protocol:
    """Read and validate one protocol YAML file."""
    data, lines = load_yaml(path)
    return protocol_from_data(data, str(path), lines)


def parse_protocol(text: str, name: str = "<string>") -> Protocol:
    """Validate protocol YAML given as text."""
    data, lines = parse_yaml(text, name)
    return protocol_from_data(data, name, lines)


def canonical_json(protocol: Protocol) -> str:
    """The protocol's resolved content (defaults filled in) as canonical JSON."""
    return json.dumps(protocol.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))


def protocol_hash(protocol: Protocol) -> str:
    """Content hash of the resolved protocol: ``sha256:`` + first 16 hex digits."""
    return "sha256:" + hashlib.sha256(canonical_json(protocol).encode()).hexdigest()[:16]


def protocol_json_schema() -> dict:
    """JSON Schema of a protocol file (any of the four kinds), for editors."""
    schema = _ADAPTER.json_schema()
    schema["$schema"] = "http://json-schema.org/draft-07/schema#"
    schema["title"] = "sawbench protocol"
    return schema
