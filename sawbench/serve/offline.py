"""The forms offline: the service worker, and the campaign it keeps on the device.

A service worker (``/sw.js``, plain JavaScript, no build step) keeps the app shell and
every trial's page in the browser's cache, so Next, Back, Reload, the overview and the
trial list work with no connection; entries wait in IndexedDB and the worker sends them,
one at a time in the order they were made, whichever tab made them. What it fetches:

- ``/offline/manifest.json``: the campaign's *offline version* (a hash of the campaign's
  files, the templates and this browser's form token: when it changes, the cached pages are
  replaced) and how many parts ``/offline/pages.json?part=K`` has;
- ``/offline/pages.json?part=K``: the pages of :data:`PART_SIZE` trials, rendered by the
  same templates as online (part 0 adds the overview, the trial list and the offline page);
- ``/offline/campaign.json``: the planned trials, what the device needs to choose the next
  trial itself (run order, conditions, stop rules);
- ``/offline/states.json``: every trial's current version and status, and the trial
  recorded last (for the controller-change warning), with an ETag.
"""
from __future__ import annotations

import gzip
import hashlib
import json
import math

from fastapi import APIRouter, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse, Response

from .. import __version__
from ..records import Store
from ..records.controller_change import is_rule_made, last_recorded
from ..store import FRAME_FIELDS
from ..templating import environment
from . import navigation, views
from .context import context_of, csrf_token, page
from .pages import STATIC, static_source
from .trial_page import PageFacts, form_state, render_trial

router = APIRouter()

#: Trial pages per ``/offline/pages.json`` part.
PART_SIZE = 100
#: The templates and scripts whose change makes every device fetch the pages again.
_TEMPLATES = ("base.html.j2", "trial.html.j2", "_field.html.j2", "overview.html.j2", "trials.html.j2",
              "message.html.j2", "_scope.html.j2", "offline.html.j2")


def _source_hash(names) -> str:
    env = environment()
    h = hashlib.sha256(__version__.encode())
    for name in names:
        h.update(env.loader.get_source(env, name)[0].encode())
    return h.hexdigest()


def offline_version(request: Request) -> str:
    """The version of the pages a device keeps: it changes with the campaign, the templates or the form token."""
    campaign = context_of(request).campaign
    h = hashlib.sha256()
    for name in ("campaign.yaml", "schedule.csv"):
        h.update((campaign.path / name).read_bytes())
    h.update(_source_hash(f"serve/{n}" for n in _TEMPLATES).encode())
    h.update(csrf_token(request).encode())
    return h.hexdigest()[:16]


def _json(request: Request, doc, headers: dict | None = None) -> Response:
    """``doc`` as JSON, gzip-compressed when the browser accepts it (the pages compress about tenfold)."""
    body = json.dumps(doc, separators=(",", ":")).encode()
    headers = dict(headers or {})
    if "gzip" in request.headers.get("accept-encoding", "") and len(body) > 1024:
        body = gzip.compress(body, compresslevel=6)
        headers["Content-Encoding"] = "gzip"
    return Response(body, media_type="application/json", headers=headers)


@router.get("/sw.js")
def service_worker():
    """The service worker, at the root so that it controls every page; its text changes with the shell's."""
    shell = _source_hash(["serve/" + STATIC[n][0].split("/", 1)[1] for n in STATIC])[:16]
    text = static_source_text("serve/sw.js").replace("__SHELL_VERSION__", shell)
    return Response(text, media_type="text/javascript")


def static_source_text(name: str) -> str:
    """The text of a template-folder file, as it is."""
    env = environment()
    return env.loader.get_source(env, name)[0]


@router.get("/offline/manifest.json")
def manifest(request: Request):
    """The offline version and the parts of the pages."""
    campaign = context_of(request).campaign
    n = len(campaign.schedule)
    return JSONResponse({"version": offline_version(request), "campaign_id": campaign.campaign_id,
                         "parts": max(1, math.ceil(n / PART_SIZE)), "trials": n})


@router.get("/offline/campaign.json")
def campaign_doc(request: Request):
    """The planned trials in run order: what choosing the next trial on the device needs."""
    campaign = context_of(request).campaign
    trials = []
    for t in sorted(campaign.schedule, key=lambda t: t.order):
        trials.append({"id": t.trial_id, "order": t.order, "test": t.test, "controller": t.controller,
                       "protocol": t.protocol, "condition": t.condition_id, "rule": t.stop_rule,
                       "direction": t.direction, "duration_ms": t.duration_ms, "impulse": t.impulse_ns,
                       "search": t.is_search_slot, "energy": t.takes_energy,
                       "rerun": bool(getattr(campaign.protocol_of(t), "rerun_aborted", True))})
    return _json(request, {"version": offline_version(request), "campaign_id": campaign.campaign_id,
                           "controllers": list(campaign.controllers), "trials": trials,
                           "tests": navigation.scope_choices(campaign)["tests"]})


@router.get("/offline/states.json")
def states(request: Request):
    """Every recorded trial's current version and status, and the trial recorded last (an ETag per store change)."""
    campaign = context_of(request).campaign
    with Store.open(campaign.path) as store:
        count = store.count()
        etag = f'"{campaign.campaign_id}-{count}"'
        if request.headers.get("if-none-match") == etag:
            return Response(status_code=304, headers={"ETag": etag})
        rows = store.current_rows()
        latest = last_recorded(campaign, store)
    i = {f: FRAME_FIELDS.index(f) for f in ("trial_id", "status", "version", "fell", "notes")}
    doc = {"count": count, "last": [latest.controller, latest.trial_id] if latest else None, "states": {
        r[i["trial_id"]]: [r[i["version"]], r[i["status"]], None if r[i["fell"]] is None else bool(r[i["fell"]]),
                           is_rule_made(r[i["status"]], r[i["notes"]])] for r in rows}}
    return _json(request, doc, headers={"ETag": etag})


@router.get("/offline/pages.json")
def pages_part(request: Request, part: int = Query(0, ge=0)):
    """The pages of one part of the trials (part 0 also the overview, the trial list and the offline page)."""
    from .pages import overview, trials
    campaign = context_of(request).campaign
    rows = sorted(campaign.schedule, key=lambda t: t.order)[part * PART_SIZE:(part + 1) * PART_SIZE]
    with Store.open(campaign.path) as store:
        current = {t.trial_id: store.latest(t.trial_id) for t in rows}
    facts = PageFacts(n_pending=views.next_pending(campaign)[1], latest=None, device=None)
    out = {}
    for t in rows:
        values, reason, mode = form_state(current[t.trial_id])
        resp = render_trial(request, t, current[t.trial_id], values, facts=facts, mode=mode, reason=reason)
        out[f"/trial/{t.trial_id}"] = resp.body.decode()
    if part == 0:
        out["/"] = overview(request).body.decode()
        out["/trials"] = trials(request, page_no="1").body.decode()
        out["/offline"] = offline_page(request).body.decode()
    return _json(request, {"version": offline_version(request), "part": part, "pages": out})


@router.get("/offline", response_class=HTMLResponse)
def offline_page(request: Request):
    """What the device shows for a page it has not kept (the history of a trial, a sheet) when offline."""
    return page(request, "offline.html.j2")
