"""The tokened address of ``sawbench serve`` as a QR code, for the terminal and the overview page.

Drawn by segno (a maintained, dependency-free QR encoder) rather than by hand: the QR
standard's Reed-Solomon coding and masking are easy to get subtly wrong. The SVG drawing is
the printed sheets' (:func:`sawbench.campaign.sheets.qr_svg`).
"""
from __future__ import annotations

import io

from ..campaign.sheets import qr_svg

__all__ = ["qr_svg", "qr_terminal"]


def qr_terminal(url: str) -> str:
    """The QR code of ``url`` drawn with block characters (two modules per line), to print."""
    import segno
    out = io.StringIO()
    segno.make(url, error="m", micro=False).terminal(out=out, compact=True)
    return out.getvalue()
