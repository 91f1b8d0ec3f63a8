"""The tokened address of ``sawbench serve`` as a QR code, for the terminal and the overview page.

Drawn by segno (a maintained, dependency-free QR encoder) rather than by hand: the QR
standard's Reed-Solomon coding and masking are easy to get subtly wrong.
"""
from __future__ import annotations

import io


def _code(url: str):
    import segno
    return segno.make(url, error="m", micro=False)


def qr_terminal(url: str) -> str:
    """The QR code of ``url`` drawn with block characters (two modules per line), to print."""
    out = io.StringIO()
    _code(url).terminal(out=out, compact=True)
    return out.getvalue()


def qr_svg(url: str, scale: int = 4) -> str:
    """The QR code of ``url`` as inline SVG markup (no script, no style attribute)."""
    return _code(url).svg_inline(scale=scale, border=4, dark="#000", light="#fff", title="address of this page")
