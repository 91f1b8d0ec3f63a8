"""Client for the sawbench impulse applicator (firmware/impulse_applicator).

``ImpulseApplicator`` speaks the versioned line protocol over a serial port;
``FireResult`` is one fire's record (commanded and MCU values, and load-cell values only when
measured); ``list_ports()`` finds boards;
``emulator.EmulatedApplicator`` runs the real firmware under simavr.
"""
from sawbench.device.client import ImpulseApplicator
from sawbench.device.errors import (
    CommandRefused,
    DeviceDisconnected,
    DeviceError,
    DeviceTimeout,
    FireAborted,
    ProtocolError,
    PullNotRecorded,
)
from sawbench.device.ports import PortInfo, list_ports
from sawbench.device.protocol import PROTOCOL_VERSION
from sawbench.device.results import DeviceInfo, FireResult, Status

__all__ = [
    "PROTOCOL_VERSION", "CommandRefused", "DeviceDisconnected", "DeviceError", "DeviceInfo", "DeviceTimeout",
    "FireAborted", "FireResult", "ImpulseApplicator", "PortInfo", "ProtocolError", "PullNotRecorded", "Status",
    "list_ports",
]
