"""What every route of ``sawbench serve`` shares: the campaign, its secrets, and page rendering.

One :class:`ServeContext` per app, kept as ``app.state.serve``; the route modules
(:mod:`~sawbench.serve.pages`, :mod:`~sawbench.serve.entry`, :mod:`~sawbench.serve.offline`)
are module-level handlers that read it from the request (:func:`context_of`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from urllib.parse import urlencode

from fastapi import Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from ..campaign import Campaign
from ..records import Store
from ..templating import environment
from . import forms, navigation, views
from .navigation import SCOPE_COOKIE, Scope
from .security import CSRF_FIELD, Csrf, apply_headers

#: What a submission id looks like (made by the form, or by the page's script for a queued entry).
SUBMISSION_ID = re.compile(r"[A-Za-z0-9_-]{8,64}")
#: The cookie naming the last trial recorded from this browser (the controller-change banner reads it).
LAST_COOKIE = "sawbench_last"
OPERATOR_COOKIE = "sawbench_operator"


@dataclass
class ServeContext:
    """The campaign an app serves and the secrets guarding it."""

    campaign: Campaign
    csrf: Csrf
    token: str | None                    # None: no token required (a loopback bind)
    hosts: set[str] | None = None        # Host names answered (None: any; the token guards the app)
    https: bool = False                  # served over TLS (cookies get the Secure flag)
    extra: dict = field(default_factory=dict)


def context_of(request: Request) -> ServeContext:
    """The :class:`ServeContext` of the app handling ``request``."""
    return request.app.state.serve


def current_scope(request: Request, test: str | None = None, controller: str | None = None) -> Scope:
    """The scope of *Next trial*: from the query when given, else the remembered one."""
    return navigation.scope_of(context_of(request).campaign, test, controller, request.cookies.get(SCOPE_COOKIE))


def page(request: Request, template: str, status: int = 200, **context) -> HTMLResponse:
    """A page rendered from ``serve/<template>`` with what every page shows (scope, CSRF token)."""
    ctx = context_of(request)
    context.setdefault("flash", None)
    context.setdefault("scope", current_scope(request))
    context.setdefault("choices", navigation.scope_choices(ctx.campaign))
    context.setdefault("id_html", views.id_html)
    html = environment().get_template(f"serve/{template}").render(
        campaign=ctx.campaign, csrf_field=CSRF_FIELD, csrf_token=csrf_token(request), **context)
    return HTMLResponse(html, status_code=status)


def csrf_token(request: Request) -> str:
    """The CSRF value a form of this browser must carry."""
    return context_of(request).csrf.form_token(request.state.csrf_cookie)


def message(request: Request, status: int, title: str, text: str) -> HTMLResponse:
    """A page with one message (a refusal, an error, "all trials recorded")."""
    return page(request, "message.html.j2", status=status, title=title, text=text)


def flash_of(campaign: Campaign, submission_id: str) -> dict | None:
    """The confirmation of a stored submission, read back from the store (None if unknown).

    ``skipped``: the trials the stop rule recorded not run with it; ``reoffered``: the
    trials whose not-run records it withdrew (an undone fall gives its repeats back).
    """
    if not SUBMISSION_ID.fullmatch(submission_id or ""):
        return None
    with Store.open(campaign.path) as store:
        sub = store.submission(submission_id)
        if sub is None:
            return None
        stored = []
        for tid, v in sub.stored:
            rec = next((r for r in store.history(tid) if r.version == v), None)
            if rec is not None:
                stored.append(rec)
    if not stored:
        return None
    first = stored[0]
    return {"trial_id": first.trial_id, "version": first.version, "status": first.status,
            "status_words": forms.STATUS_WORDS.get(first.status, first.status), "controller": first.controller,
            "skipped": [(r.trial_id, r.notes) for r in stored[1:] if r.status == "not_run"],
            "reoffered": [r.trial_id for r in stored[1:] if r.status == "pending"],
            "submission_id": submission_id}


def answer_stored(submission_id: str) -> Response:
    """The answer to a stored submission: to the next trial, the confirmation on top."""
    return RedirectResponse("/next?" + urlencode({"done": submission_id}), status_code=303)


def bare(status: int, text: str) -> Response:
    """A plain-text answer with the security headers (for requests that get no page)."""
    return apply_headers(Response(text, status_code=status, media_type="text/plain"))


def set_cookie(request: Request, response: Response, name: str, value: str, *, samesite: str = "strict",
               max_age: int | None = None) -> None:
    """Set one of the app's cookies: HttpOnly, for the whole app, Secure when served over HTTPS."""
    response.set_cookie(name, value, httponly=True, samesite=samesite, path="/", max_age=max_age,
                        secure=context_of(request).https)
