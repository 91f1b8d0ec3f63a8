"""Serial port discovery."""
from __future__ import annotations

from dataclasses import dataclass

# USB vendor ids of boards and USB-serial chips used on Uno/Nano clones.
_KNOWN_VIDS = {0x2341: "Arduino", 0x2A03: "Arduino", 0x1A86: "CH340", 0x0403: "FTDI", 0x10C4: "CP210x"}


@dataclass(frozen=True)
class PortInfo:
    device: str
    description: str
    hwid: str
    likely_board: bool


def list_ports() -> list[PortInfo]:
    """Serial ports of this machine, likely Uno/Nano boards first."""
    try:
        from serial.tools import list_ports as lp
    except ImportError:
        from sawbench.errors import NotAvailable

        raise NotAvailable("listing serial ports", "device") from None
    out = []
    for p in lp.comports():
        vid = getattr(p, "vid", None)
        out.append(PortInfo(p.device, p.description or "", p.hwid or "", vid in _KNOWN_VIDS))
    return sorted(out, key=lambda p: (not p.likely_board, p.device))
