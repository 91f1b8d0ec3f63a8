"""Protocols: declarative descriptions of the four tests of the paper."""
from .loader import canonical_json, load_protocol, parse_protocol, protocol_from_data, protocol_hash, protocol_json_schema, upgrade_protocol_data
from .models import (
    DIRECTIONS, G_M_S2, PROTOCOL_SCHEMA_VERSION, EnergyProtocol, Force, Protocol, PushProtocol, PushSearch,
    RotationProtocol, SimSettings, VelocityProtocol, Walk,
)

__all__ = [
    "DIRECTIONS", "G_M_S2", "PROTOCOL_SCHEMA_VERSION", "EnergyProtocol", "Force", "Protocol", "PushProtocol", "PushSearch",
    "RotationProtocol", "SimSettings", "VelocityProtocol", "Walk", "canonical_json", "load_protocol",
    "parse_protocol", "protocol_from_data", "protocol_hash", "protocol_json_schema", "upgrade_protocol_data",
]
