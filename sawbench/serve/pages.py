"""The pages that show the campaign: overview, next trial, trial list, history, sheets, static files."""
from __future__ import annotations

from urllib.parse import quote, urlencode

from fastapi import APIRouter, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.exceptions import HTTPException

from ..records import Store
from ..templating import environment
from . import navigation, views
from .context import context_of, current_scope, flash_of, page, set_cookie
from .navigation import SCOPE_COOKIE, Scope
from .security import SHEET_CSP

router = APIRouter()

#: Static files, by the name in the URL -> (template file, media type). Nothing else is served.
STATIC = {"serve.css": ("serve/serve.css", "text/css"), "serve.js": ("serve/serve.js", "text/javascript"),
          "db.js": ("serve/db.js", "text/javascript"), "entry.js": ("serve/entry.js", "text/javascript")}


def static_source(name: str) -> str:
    """The text of static file ``name`` (a key of :data:`STATIC`)."""
    env = environment()
    source, _, _ = env.loader.get_source(env, STATIC[name][0])
    return source


def trial_row(campaign, trial_id: str):
    """The planned trial ``trial_id`` (404 when the campaign has none)."""
    from ..errors import CampaignError
    try:
        return campaign.trial(trial_id)
    except CampaignError:
        raise HTTPException(404, f"no trial {trial_id!r} in this campaign") from None


def qr_markup(url: str | None) -> str:
    """Inline SVG of the QR code of ``url`` ('' when there is no address to show)."""
    if not url:
        return ""
    from markupsafe import Markup

    from .qr import qr_svg
    return Markup(qr_svg(url))


@router.get("/", response_class=HTMLResponse)
def overview(request: Request):
    """Progress, success so far, the address to open and its QR code, the scope of *Next*."""
    campaign = context_of(request).campaign
    scope = current_scope(request)
    nxt, n_pending = views.next_pending(campaign, scope)
    url = request.app.state.public_url
    energy = views.energy_summary(campaign.path)
    return page(request, "overview.html.j2", data=views.overview(campaign.path), next_trial=nxt,
                n_pending=n_pending, sheets=list(views.sheet_files(campaign)), public_url=url, qr=qr_markup(url),
                energy=energy is not None, missing_energy=(energy or (0, ""))[0], energy_words=(energy or (0, ""))[1])


@router.get("/next")
def next_trial(request: Request, done: str = "", test: str | None = None, controller: str | None = None,
               first: int | None = Query(None, alias="from"), last: int | None = Query(None, alias="to")):
    """The next trial to run in the scope (a redirect), or the "All trials recorded" page.

    ``from`` and ``to`` (run-order numbers, a printed sheet's page): the next trial among those.
    """
    campaign = context_of(request).campaign
    scope = current_scope(request, test, controller)
    orders = (first, last) if first is not None and last is not None else None
    nxt, _ = views.next_pending(campaign, Scope() if orders else scope, orders)
    flash = flash_of(campaign, done) if done else None
    if nxt is None:
        words = f"Every planned trial of {scope.label()} has a record." if scope else \
            "Every planned trial of the campaign has a record."
        if orders:
            words = f"Every trial of this sheet page (#{orders[0]} to #{orders[1]}) has a record."
        resp = page(request, "message.html.j2", title="All trials recorded", text=words, flash=flash, scope=scope)
    else:
        query = "?" + urlencode({"done": done}) if flash else ""
        resp = RedirectResponse(f"/trial/{quote(nxt.trial_id, safe='')}{query}", status_code=303)
    if test is not None or controller is not None:  # a choice made: remember it
        set_cookie(request, resp, SCOPE_COOKIE, scope.cookie(), samesite="lax", max_age=180 * 24 * 3600)
    return resp


@router.get("/trials", response_class=HTMLResponse)
def trials(request: Request, test: str = "", controller: str = "", status: str = "", q: str = "",
           page_no: str = Query("1", alias="page")):
    """The planned trials with their status, filtered and paged."""
    campaign = context_of(request).campaign
    try:
        number = int(page_no)
    except ValueError:
        number = 1
    filters = {"test": test, "controller": controller, "status": status, "q": q[:100]}
    listing = navigation.filter_trials(views.trial_rows(campaign.path), page=number, **filters)
    return page(request, "trials.html.j2", listing=listing, filters=filters, statuses=navigation.LIST_STATUSES,
                query=request.url.query, per_page=navigation.PER_PAGE)


@router.get("/trial/{trial_id}/history", response_class=HTMLResponse)
def history(request: Request, trial_id: str):
    """Every version of a trial's record, oldest first."""
    campaign = context_of(request).campaign
    row = trial_row(campaign, trial_id)
    with Store.open(campaign.path) as store:
        versions = store.history(trial_id)
    return page(request, "history.html.j2", row=row, versions=[views.record_view(r) for r in versions])


@router.get("/trial/{trial_id}/state")
def state(request: Request, trial_id: str):
    """The trial's current version and status (polled by the page to warn of a conflict)."""
    campaign = context_of(request).campaign
    trial_row(campaign, trial_id)
    with Store.open(campaign.path) as store:
        current = store.latest(trial_id)
    return JSONResponse({"trial_id": trial_id, "version": current.version if current else 0,
                         "status": current.status if current else "pending"})


@router.get("/sheets", response_class=HTMLResponse)
def sheets(request: Request):
    """The list of printable trial sheets."""
    return page(request, "sheets.html.j2", sheets=list(views.sheet_files(context_of(request).campaign)))


@router.get("/sheets/{name}")
def sheet(request: Request, name: str):
    """One printable sheet, chosen by name among the campaign's, drawn with a QR code per page of this address."""
    from ..campaign.sheets import render_sheet, sheet_groups
    campaign = context_of(request).campaign
    groups = sheet_groups(campaign)  # the name only selects among these
    if name not in groups:
        raise HTTPException(404, f"no trial sheet {name!r}; see /sheets")
    trials, run_order = groups[name]
    origin = f"{request.url.scheme}://{request.url.netloc}"
    resp = HTMLResponse(render_sheet(campaign, trials, folder_name=campaign.path.name, run_order=run_order,
                                     base_url=views.public_origin(request.app.state.public_url) or origin))
    resp.headers["Content-Security-Policy"] = SHEET_CSP
    return resp


@router.get("/static/{name}")
def static(name: str):
    """The stylesheet and the scripts (a fixed list)."""
    if name not in STATIC:
        raise HTTPException(404, "no such file")
    return Response(static_source(name), media_type=STATIC[name][1])


@router.get("/tls/ca.crt")
def tls_authority(request: Request):
    """The campaign's TLS authority, to install on a tablet (public: it is a certificate, no secret)."""
    from .tls import TLS_FOLDER
    path = context_of(request).campaign.path / TLS_FOLDER / "ca.crt"
    if not path.is_file():
        raise HTTPException(404, "this campaign has no TLS authority (serve --https makes one)")
    return Response(path.read_bytes(), media_type="application/x-x509-ca-cert",
                    headers={"Content-Disposition": 'attachment; filename="sawbench-campaign-ca.crt"'})
