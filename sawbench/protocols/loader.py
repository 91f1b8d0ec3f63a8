"""Loading, hashing and upgrading protocol files."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import pydantic

from ..errors import ValidationError
from ..trials.trial import TestName
from ..yamlio import LineMap, format_pydantic_errors, load_yaml, parse_yaml
from .models import PROTOCOL_SCHEMA_VERSION, PROTOCOL_TYPES, Protocol

_ADAPTER = pydantic.TypeAdapter(Protocol)


#: The simulation's standing time before a rotation or walk in schema 1 (``sim.settle_s``'s default).
_SCHEMA1_SIM_SETTLE_S = 2.0


def _upgrade_1_to_2(data: dict) -> dict:
    """Schema 1 -> 2: ``sim.settle_s`` becomes the protocol's ``settle_s``.

    In schema 1 a push stood for the protocol's ``settle_s`` and ignored ``sim.settle_s``,
    while rotations and walks had no ``settle_s`` and stood for ``sim.settle_s`` (default
    2 s) in simulation. The upgrade keeps what the simulation did: a push drops
    ``sim.settle_s``; a rotation or walk takes it (or 2 s) as its ``settle_s``.
    """
    data = dict(data)
    sim = data.get("sim")
    old = None
    if isinstance(sim, dict) and "settle_s" in sim:
        sim = dict(sim)
        old = sim.pop("settle_s")
        data["sim"] = sim
    if data.get("test") != TestName.PUSH and "settle_s" not in data:
        data["settle_s"] = _SCHEMA1_SIM_SETTLE_S if old is None else old
    data["schema_version"] = 2
    return data


#: Upgrade steps: version -> function turning a document of that version into the next one.
_UPGRADES = {1: _upgrade_1_to_2}


def upgrade_protocol_data(data: dict, name: str, line_map: LineMap | None = None) -> dict:
    """Upgrade a protocol document of an older schema version to the current one.

    Documents without ``schema_version`` are taken to be current. A current document that
    still has a field an upgrade removed gets an error saying where the field went.
    """
    version = data.get("schema_version", PROTOCOL_SCHEMA_VERSION)
    if not isinstance(version, int) or isinstance(version, bool):
        raise ValidationError(f"{_where(name, line_map, ('schema_version',))}: schema_version: "
                              f"expected an integer, got {version!r}")
    if version > PROTOCOL_SCHEMA_VERSION:
        raise ValidationError(
            f"{name}: schema_version {version} is newer than this sawbench understands "
            f"({PROTOCOL_SCHEMA_VERSION}); upgrade sawbench")
    if version < min(_UPGRADES):
        raise ValidationError(f"{_where(name, line_map, ('schema_version',))}: schema_version: "
                              f"{version} is not a protocol schema version (1 to {PROTOCOL_SCHEMA_VERSION})")
    sim = data.get("sim")
    if version == PROTOCOL_SCHEMA_VERSION and isinstance(sim, dict) and "settle_s" in sim:
        raise ValidationError(
            f"{_where(name, line_map, ('sim', 'settle_s'))}: sim.settle_s: removed in protocol schema 2; "
            "the standing time before a trial is the protocol's own `settle_s` (on hardware and in "
            "simulation): move the value there, or declare `schema_version: 1` to have the file upgraded")
    while version < PROTOCOL_SCHEMA_VERSION:
        data = _UPGRADES[version](data)
        version = data["schema_version"]
    return data


def _where(name: str, line_map: LineMap | None, path: tuple) -> str:
    line = line_map.line_of(path) if line_map else None
    return f"{name}:{line}" if line else name


def protocol_from_data(data: Any, name: str, line_map: LineMap | None = None) -> Protocol:
    """Validate already-parsed protocol data; errors name ``name`` and the line."""
    if not isinstance(data, dict):
        raise ValidationError(f"{name}: expected a mapping of protocol fields, got {type(data).__name__}")
    test = data.get("test")
    if test not in PROTOCOL_TYPES:
        raise ValidationError(f"{_where(name, line_map, ('test',))}: test: expected one of {', '.join(PROTOCOL_TYPES)}, got {test!r}")
    data = upgrade_protocol_data(data, name, line_map)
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
