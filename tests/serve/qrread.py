"""Reading QR codes back with zxing-cpp, an independent decoder: from module grids and from segno's inline SVG."""
from __future__ import annotations

import re

import numpy as np
import pytest


def decode(modules) -> list[str]:
    """Decode a QR module matrix (True: dark)."""
    zxingcpp = pytest.importorskip("zxingcpp")
    img = np.kron(np.where(np.array(modules), 0, 255).astype(np.uint8), np.ones((4, 4), dtype=np.uint8))
    return [r.text for r in zxingcpp.read_barcodes(img)]


def svg_modules(svg, scale: int) -> list[list[bool]]:
    """The modules of segno's inline SVG (a BeautifulSoup tag): its path's "M x y" moves and "h n" dark runs."""
    path = svg.select_one("path.qrline")["d"]
    size = int(svg["width"]) // scale
    grid = [[False] * size for _ in range(size)]
    x = y = 0.0
    for op, a, b in re.findall(r"([Mmh])(-?[\d.]+)(?: (-?[\d.]+))?", path):
        if op == "M":
            x, y = float(a), float(b)
        elif op == "m":
            x, y = x + float(a), y + float(b)
        else:
            for i in range(int(float(a))):
                grid[int(y - 0.5)][int(x) + i] = True
            x += float(a)
    return grid
