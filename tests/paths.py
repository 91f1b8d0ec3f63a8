"""Paths used by tests (importable as ``paths`` from every test folder)."""
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PROTOCOLS = REPO / "protocols"
SHARED = REPO.parent / "shared"
