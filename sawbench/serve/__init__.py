"""``sawbench serve``: the campaign's data-entry forms in a browser on the lab network.

The web framework is an optional extra (``pip install 'sawbench[serve]'``); importing
this package works without it, and :func:`create_app` says what to install.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import NotAvailable
from .security import is_loopback, new_token

if TYPE_CHECKING:  # pragma: no cover
    from fastapi import FastAPI

__all__ = ["create_app", "is_loopback", "new_token"]


def create_app(campaign_dir: str | Path, *, require_token: bool, token: str | None = None,
               allowed_hosts: list[str] | None = None, **options) -> "FastAPI":
    """The web app for a campaign folder (see :func:`sawbench.serve.app.create_app`)."""
    try:
        import fastapi  # noqa: F401
        import multipart  # noqa: F401  (form parsing)
    except ImportError:
        raise NotAvailable("sawbench serve", "serve") from None
    from .app import create_app as _create
    return _create(campaign_dir, require_token=require_token, token=token, allowed_hosts=allowed_hosts, **options)
