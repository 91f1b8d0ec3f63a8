"""The web app of ``sawbench serve``: campaign overview, next trial, outcome forms.

Every page is plain HTML from the jinja2 templates in ``reports/templates/serve/`` (the
package's ``_templates/serve/``); scripts add what a flaky lab network needs (see
:mod:`sawbench.serve.offline`), and everything works without JavaScript. The routes are
module-level handlers in three routers: :mod:`~sawbench.serve.pages` (what the campaign
shows), :mod:`~sawbench.serve.entry` (a trial's form and its submission) and
:mod:`~sawbench.serve.offline` (the service worker and the data it keeps on the device).
They share one :class:`~sawbench.serve.context.ServeContext`.

Requests pass, outermost first: :class:`~sawbench.serve.guard.AccessGuard` (Host, token
and CSRF cookie, from the headers alone), :class:`~sawbench.serve.security.HeadAsGet`,
:class:`~sawbench.serve.security.BodyLimit` (the size limit), then the routes.
"""
from __future__ import annotations

import warnings
from pathlib import Path

from fastapi import FastAPI, Request
from starlette.exceptions import HTTPException as StarletteHTTPException

from ..campaign import load_campaign
from ..errors import SawbenchError, StoreBusy
from . import entry, offline, pages
from .context import ServeContext, bare, message
from .guard import AccessGuard
from .secrets_file import load_secrets
from .security import MAX_BODY_BYTES, BodyLimit, Csrf, HeadAsGet, new_token


def create_app(campaign_dir: str | Path, *, require_token: bool, token: str | None = None,
               allowed_hosts: list[str] | None = None, max_body_bytes: int = MAX_BODY_BYTES,
               rotate_token: bool = False, public_url: str | None = None, https: bool = False) -> FastAPI:
    """The web app for the campaign in ``campaign_dir``.

    ``require_token``: refuse every request without the access ``token`` (None: the
    campaign's saved token, see :mod:`sawbench.serve.secrets_file`; read it back as
    ``app.state.token``). Pass True whenever the app is bound to a non-loopback address
    (see :func:`sawbench.serve.security.is_loopback`). ``rotate_token``: replace the saved
    token with a new one first. The CSRF secret is the campaign's saved one, so forms
    opened before a restart still verify. ``allowed_hosts``: if given, requests whose
    Host header names another host are refused (guards a loopback-only app against DNS
    rebinding). ``public_url``: the address to open, shown with its QR code on the overview.
    ``https``: the app is served over TLS (its cookies are marked Secure).
    """
    campaign = load_campaign(campaign_dir)
    try:
        saved = load_secrets(campaign.path, rotate_token=rotate_token)
        secret, saved_token = saved.csrf_secret, saved.token
    except OSError as exc:  # a read-only campaign folder: forms work until the next restart
        warnings.warn(f"{campaign.path}: cannot keep the serve secrets ({exc}); a restart will expire open forms "
                      "and change the token", stacklevel=2)
        secret, saved_token = None, new_token()
    if require_token and not token:
        token = saved_token
    app = FastAPI(title="sawbench", docs_url=None, redoc_url=None, openapi_url=None)
    hosts = {h.lower() for h in allowed_hosts} if allowed_hosts else None
    ctx = ServeContext(campaign=campaign, csrf=Csrf(secret), token=token if require_token else None, hosts=hosts,
                       https=https)
    app.state.serve = ctx
    app.state.campaign = campaign
    app.state.token = ctx.token
    app.state.public_url = public_url
    app.state.max_body_bytes = max_body_bytes
    for router in (pages.router, entry.router, offline.router):
        app.include_router(router)
    app.add_exception_handler(StarletteHTTPException, http_error)
    app.add_exception_handler(StoreBusy, store_busy)
    app.add_exception_handler(SawbenchError, refused)
    # the last added runs first: the guard answers from the headers before anything reads a body
    app.add_middleware(BodyLimit, max_bytes=max_body_bytes)
    app.add_middleware(HeadAsGet)
    app.add_middleware(AccessGuard, token=ctx.token, hosts=hosts, secure=https)
    return app


async def http_error(request: Request, exc: StarletteHTTPException):
    """A 404 or another refusal as a page (plain text before the guard has run)."""
    if "csrf_cookie" not in request.scope.get("state", {}):
        return bare(exc.status_code, str(exc.detail))
    return message(request, exc.status_code, "Not found" if exc.status_code == 404 else "Refused", str(exc.detail))


async def store_busy(request: Request, exc: StoreBusy):
    """Another program holds the store's write lock: say so, and that submitting again works."""
    return message(request, 503, "Store busy", f"{exc} (another program is writing; submit again)")


async def refused(request: Request, exc: SawbenchError):
    """A library refusal (bad input) as a page."""
    return message(request, 400, "Refused", str(exc))
