"""The web app of ``sawbench serve``: campaign overview, next trial, outcome forms.

Every page is plain HTML from the jinja2 templates in ``reports/templates/serve/``; a
small script (``serve.js``) adds what a flaky lab network needs (a draft kept in the
browser, an offline queue, an online / offline / queued indicator, a warning when
someone else records the open trial), and everything works without JavaScript.

Writes go through :func:`sawbench.records.record_trial` with the version the form was
rendered with, so a ``sawbench record`` process (or a second browser) writing the same
campaign never has its entry silently overwritten: the form reports the conflict and
shows what was recorded. Every form carries a random ``submission_id``, stored with the
records it wrote (:meth:`sawbench.store.Store.submission`): a repeated POST (a retry, a
double tap, a replayed offline queue) stores nothing more and is answered as the first.
The confirmation is read back from the store by that id, so it survives a restart.
"""
from __future__ import annotations

import re
import secrets
import tempfile
import warnings
from pathlib import Path
from urllib.parse import quote, unquote, urlencode

from fastapi import FastAPI, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from ..campaign import Campaign, load_campaign
from ..errors import CampaignError, SawbenchError, StoreBusy, ValidationError
from ..records import RecordConflict, Store, record_trial
from ..records.outcome import parse_log_window
from ..store import DuplicateSubmission, Submission
from ..templating import environment
from ..trials.trial import Trial
from . import forms, navigation, views
from .navigation import SCOPE_COOKIE, Scope
from .secrets_file import load_secrets
from .security import (
    CSRF_COOKIE, CSRF_FIELD, MAX_BODY_BYTES, MAX_FORM_FIELDS, SECURITY_HEADERS, SHEET_CSP, TOKEN_COOKIE, BodyLimit,
    Csrf, HeadAsGet, new_token, same_secret,
)

OPERATOR_COOKIE = "sawbench_operator"
#: Static files, by the name in the URL -> (template file, media type). Nothing else is served.
STATIC = {"serve.css": ("serve/serve.css", "text/css"), "serve.js": ("serve/serve.js", "text/javascript")}
#: What a submission id looks like (made by the form, or by serve.js for a queued entry).
SUBMISSION_ID = re.compile(r"[A-Za-z0-9_-]{8,64}")
#: The reason filled in on a re-run of an aborted trial.
RERUN_REASON = "re-run after abort"
#: The one path served without the token: the stylesheet of the token page (it holds no campaign data).
PUBLIC_PATH = "/static/serve.css"


def _static_source(name: str) -> str:
    env = environment()
    source, _, _ = env.loader.get_source(env, STATIC[name][0])
    return source


def create_app(campaign_dir: str | Path, *, require_token: bool, token: str | None = None,
               allowed_hosts: list[str] | None = None, max_body_bytes: int = MAX_BODY_BYTES,
               rotate_token: bool = False, public_url: str | None = None) -> FastAPI:
    """The web app for the campaign in ``campaign_dir``.

    ``require_token``: refuse every request without the access ``token`` (None: the
    campaign's saved token, see :mod:`sawbench.serve.secrets_file`; read it back as
    ``app.state.token``). Pass True whenever the app is bound to a non-loopback address
    (see :func:`sawbench.serve.security.is_loopback`). ``rotate_token``: replace the saved
    token with a new one first. The CSRF secret is the campaign's saved one, so forms
    opened before a restart still verify. ``allowed_hosts``: if given, requests whose
    Host header names another host are refused (guards a loopback-only app against DNS
    rebinding). ``public_url``: the address to open, shown with its QR code on the overview.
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
    app.state.campaign = campaign
    app.state.token = token if require_token else None
    app.state.public_url = public_url
    csrf = Csrf(secret)
    hosts = {h.lower() for h in allowed_hosts} if allowed_hosts else None

    # ---------------------------------------------------------------- rendering helpers
    def page(request: Request, template: str, status: int = 200, **context) -> HTMLResponse:
        cookie = request.state.csrf_cookie
        context.setdefault("flash", None)
        context.setdefault("scope", current_scope(request))
        context.setdefault("choices", navigation.scope_choices(campaign))
        html = environment().get_template(f"serve/{template}").render(
            campaign=campaign, csrf_field=CSRF_FIELD, csrf_token=csrf.form_token(cookie), **context)
        return HTMLResponse(html, status_code=status)

    def current_scope(request: Request, test: str | None = None, controller: str | None = None) -> Scope:
        return navigation.scope_of(campaign, test, controller, request.cookies.get(SCOPE_COOKIE))

    def flash_of(submission_id: str) -> dict | None:
        """The confirmation of a stored submission, read back from the store (None if unknown)."""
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
                "status_words": forms.STATUS_WORDS.get(first.status, first.status),
                "skipped": [(r.trial_id, r.notes) for r in stored[1:]], "submission_id": submission_id}

    def answer_stored(sub: Submission) -> Response:
        """The answer to a stored submission: to the next trial, the confirmation on top."""
        return RedirectResponse("/next?" + urlencode({"done": sub.submission_id}), status_code=303)

    def message(request: Request, status: int, title: str, text: str) -> HTMLResponse:
        return page(request, "message.html.j2", status=status, title=title, text=text)

    # ---------------------------------------------------------------- middleware
    @app.middleware("http")
    async def guard(request: Request, call_next):
        if hosts is not None:
            host = (request.headers.get("host") or "").rsplit(":", 1)[0].strip("[]").lower()
            if host not in hosts:
                return _bare(400, "unknown host")
        if require_token:
            given = request.query_params.get("token")
            if given is not None and same_secret(given, token):
                if request.method in ("GET", "HEAD"):
                    rest = [(k, v) for k, v in request.query_params.multi_items() if k != "token"]
                    target = request.url.path + ("?" + urlencode(rest) if rest else "")
                    resp = RedirectResponse(target, status_code=303)
                    resp.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="lax", path="/")
                    _headers(resp)
                    return resp
            elif not same_secret(request.cookies.get(TOKEN_COOKIE), token) and request.url.path != PUBLIC_PATH:
                return _token_page()
        cookie = request.cookies.get(CSRF_COOKIE) or ""
        fresh = not (16 <= len(cookie) <= 64 and cookie.isascii())
        request.state.csrf_cookie = Csrf.new_cookie() if fresh else cookie
        response = await call_next(request)
        if fresh:
            response.set_cookie(CSRF_COOKIE, request.state.csrf_cookie, httponly=True, samesite="strict", path="/")
        _headers(response)
        return response

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException):
        if not hasattr(request.state, "csrf_cookie"):
            return _bare(exc.status_code, str(exc.detail))
        return message(request, exc.status_code, "Not found" if exc.status_code == 404 else "Refused",
                       str(exc.detail))

    @app.exception_handler(StoreBusy)
    async def busy(request: Request, exc: StoreBusy):
        return message(request, 503, "Store busy", f"{exc} (another program is writing; submit again)")

    @app.exception_handler(SawbenchError)
    async def sawbench_error(request: Request, exc: SawbenchError):
        return message(request, 400, "Refused", str(exc))

    # ---------------------------------------------------------------- pages
    @app.get("/", response_class=HTMLResponse)
    def overview(request: Request):
        data = views.overview(campaign.path)
        scope = current_scope(request)
        nxt, n_pending = views.next_pending(campaign, scope)
        url = app.state.public_url
        return page(request, "overview.html.j2", data=data, next_trial=nxt, n_pending=n_pending,
                    sheets=list(views.sheet_files(campaign)), choices=navigation.scope_choices(campaign),
                    public_url=url, qr=qr_markup(url))

    @app.get("/next")
    def next_trial(request: Request, done: str = "", test: str | None = None, controller: str | None = None):
        scope = current_scope(request, test, controller)
        nxt, _ = views.next_pending(campaign, scope)
        flash = flash_of(done) if done else None
        if nxt is None:
            words = f"Every planned trial of {scope.label()} has a record." if scope else \
                "Every planned trial of the campaign has a record."
            resp = page(request, "message.html.j2", title="All trials recorded", text=words, flash=flash, scope=scope)
        else:
            query = "?" + urlencode({"done": done}) if flash else ""
            resp = RedirectResponse(f"/trial/{quote(nxt.trial_id, safe='')}{query}", status_code=303)
        if test is not None or controller is not None:  # a choice made: remember it
            resp.set_cookie(SCOPE_COOKIE, scope.cookie(), httponly=True, samesite="lax", path="/",
                            max_age=180 * 24 * 3600)
        return resp

    @app.get("/trials", response_class=HTMLResponse)
    def trials(request: Request, test: str = "", controller: str = "", status: str = "", q: str = "",
               page_no: str = Query("1", alias="page")):
        try:
            number = int(page_no)
        except ValueError:
            number = 1
        filters = {"test": test, "controller": controller, "status": status, "q": q[:100]}
        listing = navigation.filter_trials(views.trial_rows(campaign.path), page=number, **filters)
        return page(request, "trials.html.j2", listing=listing, filters=filters,
                    choices=navigation.scope_choices(campaign), statuses=navigation.LIST_STATUSES)

    @app.get("/trial/{trial_id}", response_class=HTMLResponse)
    def trial(request: Request, trial_id: str, done: str = "", undo: str = ""):
        row = _row(campaign, trial_id)
        with Store.open(campaign.path) as store:
            versions = store.history(trial_id)
        current = versions[-1] if versions else None
        values = forms.record_values(current) if current else {}
        reason, mode = "", ""
        if current is not None and undo == str(current.version):
            # undo: a correction back to the version before (or of the values, for a first record)
            earlier = versions[-2] if len(versions) > 1 else None
            values = forms.record_values(earlier) if earlier is not None else values
            reason = f"undo of version {current.version}: entered by mistake"
            mode = "undo"
        elif current is not None and current.status == "aborted":
            values, reason, mode = {}, RERUN_REASON, "rerun"
        return trial_form(request, row, current, values, flash=flash_of(done) if done else None, reason=reason,
                          mode=mode, operator=unquote(request.cookies.get(OPERATOR_COOKIE, "")))

    def trial_form(request: Request, row: Trial, current, values: dict, *, status: int = 200,
                   errors: forms.FormErrors | None = None, conflict=None, flash=None, reason: str = "",
                   operator: str = "", submitted: dict | None = None, mode: str = "") -> HTMLResponse:
        errors = errors or forms.FormErrors()
        outcome = forms.outcome_fields(row.test, values)
        status_input = forms.status_field(values)
        extra = forms.text_fields(values, default_operator=operator)
        log_inputs = forms.log_fields(row, values)
        for f in outcome + [status_input] + extra + log_inputs:
            f.errors = errors.fields.get(f.name, [])
        labels = forms.labels_of(row.test)
        summary = [(name, labels.get(name, name), _without_label(msg, labels.get(name, name)))
                   for name, msgs in errors.fields.items() for msg in msgs]
        order = [f.name for f in outcome if f.primary] + ["status", "reason"] + [
            f.name for f in outcome if not f.primary] + [f.name for f in log_inputs + extra]
        summary.sort(key=lambda x: order.index(x[0]) if x[0] in order else len(order))
        scope = current_scope(request)
        _, n_pending = views.next_pending(campaign, scope)
        previous = navigation.previous_in_run_order(campaign, row)
        return page(request, "trial.html.j2", status=status, row=row, settings=views.trial_settings(campaign, row),
                    procedure=views.procedure_text(campaign, row), stop_rule=views.stop_rule_of(campaign, row),
                    stop_rule_here=views.stop_rule_here(campaign, row),
                    current=current, current_view=views.record_view(current) if current else [],
                    version=current.version if current else 0, primary=[f for f in outcome if f.primary],
                    secondary=[f for f in outcome if not f.primary], status_input=status_input,
                    status_words=forms.STATUS_WORDS, extra=extra, log_inputs=log_inputs, errors=errors,
                    summary=summary, first_bad=summary[0][0] if summary else "",
                    reason_errors=errors.fields.get("reason", []), reason=reason, conflict=conflict,
                    submitted=submitted or {}, flash=flash, total=len(campaign.schedule), n_pending=n_pending,
                    previous=previous, switch=previous is not None and previous.controller != row.controller,
                    mode=mode, submission_id=secrets.token_urlsafe(16), scope=scope)

    @app.post("/trial/{trial_id}", response_class=HTMLResponse)
    async def submit(request: Request, trial_id: str):
        row = _row(campaign, trial_id)
        form = await request.form(max_files=1, max_fields=MAX_FORM_FIELDS, max_part_size=max_body_bytes)
        fields: dict[str, str] = {}
        upload = None
        for k, v in form.multi_items():
            if isinstance(v, str):
                fields[k] = v  # a repeated field: the last one wins, as with a repeated --set
            elif k != "log":
                await form.close()
                return message(request, 400, "Form refused", "Only a motor log can be uploaded with a trial's form.")
            elif v.filename:
                upload = v
        if not csrf.valid(request.state.csrf_cookie, fields.get(CSRF_FIELD)):
            await form.close()
            return message(request, 403, "Form expired",
                           "This form could not be verified (it is old, or came from another site). "
                           "Open the trial again and re-enter the values.")
        sid = fields.get("submission_id", "")
        if sid and not SUBMISSION_ID.fullmatch(sid):
            await form.close()
            return message(request, 400, "Form refused", "The form's submission id is malformed; open the trial again.")
        if sid:
            with Store.open(campaign.path) as store:
                first = store.submission(sid)
            if first is not None:  # stored before: a retry, a double tap or a replayed queue
                await form.close()
                return answer_stored(first)
        else:  # a client that sends none (a script): one is made, so the confirmation can be shown
            fields["submission_id"] = secrets.token_urlsafe(16)
        try:
            with tempfile.TemporaryDirectory(prefix="sawbench-upload-") as tmp:
                log = await _save_upload(upload, Path(tmp)) if upload is not None else None
                return await run_in_threadpool(_record, request, row, fields, log,
                                               Path(upload.filename).name if upload is not None else None)
        finally:
            await form.close()

    def _record(request: Request, row: Trial, fields: dict[str, str], log: Path | None = None,
                log_name: str | None = None) -> Response:
        trial_id = row.trial_id
        try:
            expected = int(fields.get("version", ""))
            if expected < 0:
                raise ValueError
        except ValueError:
            return message(request, 400, "Form incomplete", "The form lacks the version it was opened with; "
                           "open the trial again.")
        reason = fields.get("reason", "")
        allow = fields.get("allow_suspicious", "") in ("1", "on", "yes", "true")
        window_text = fields.get("log_window_s", "").strip()
        values = {k: v for k, v in fields.items() if k not in forms.META_FIELDS and k != "log_window_s"}
        operator = values.get("operator", "")

        def conflict(current) -> HTMLResponse:
            return trial_form(request, row, current, values, status=409, conflict=current,
                              submitted={k: v for k, v in values.items() if v.strip()}, reason=reason,
                              operator=operator)

        with Store.open(campaign.path) as store:
            current = store.latest(trial_id)
            first = store.submission(fields["submission_id"])
        if first is not None:
            return answer_stored(first)
        if (current.version if current else 0) != expected:
            return conflict(current)
        try:
            window = parse_log_window(window_text)
            if window is not None and log is None:
                raise ValidationError("log_window_s: a walking window goes with a motor log; choose the log file")
            stored = record_trial(campaign, trial_id, values, reason=reason or None, allow_suspicious=allow,
                                  expected_version=expected, log=log, window_s=window,
                                  submission_id=fields["submission_id"])
        except DuplicateSubmission as exc:  # the same submission, stored meanwhile by a parallel request
            return answer_stored(exc.first)
        except RecordConflict as exc:
            with Store.open(campaign.path) as store:
                first = store.submission(fields["submission_id"])
            return answer_stored(first) if first is not None else conflict(exc.current)
        except ValidationError as exc:
            with Store.open(campaign.path) as store:
                now = store.latest(trial_id)
            if (now.version if now else 0) != expected:  # recorded between our check and the write
                return conflict(now)
            if log is not None and str(log) in str(exc):  # the log itself: at its input, under its own name
                errors = forms.FormErrors()
                errors.add("log", str(exc).replace(str(log), str(log_name)).replace("\n  - ", "; "))
            else:
                errors = forms.explain(row, values, exc, correction=current is not None, reason=reason)
            return trial_form(request, row, current, values, status=422, errors=errors, reason=reason,
                              operator=operator)
        first = stored[0]
        resp = answer_stored(Submission(fields["submission_id"], first.trial_id, first.version,
                                        [(r.trial_id, r.version) for r in stored]))
        if operator.strip():
            resp.set_cookie(OPERATOR_COOKIE, quote(operator.strip()[:100]), httponly=True, samesite="strict",
                            path="/")
        return resp

    @app.get("/trial/{trial_id}/history", response_class=HTMLResponse)
    def history(request: Request, trial_id: str):
        row = _row(campaign, trial_id)
        with Store.open(campaign.path) as store:
            versions = store.history(trial_id)
        return page(request, "history.html.j2", row=row, versions=[views.record_view(r) for r in versions])

    @app.get("/trial/{trial_id}/state")
    def state(trial_id: str):
        """The trial's current version and status (polled by serve.js to warn of a conflict)."""
        _row(campaign, trial_id)
        with Store.open(campaign.path) as store:
            current = store.latest(trial_id)
        return JSONResponse({"trial_id": trial_id, "version": current.version if current else 0,
                             "status": current.status if current else "pending"})

    @app.get("/sheets", response_class=HTMLResponse)
    def sheets(request: Request):
        return page(request, "sheets.html.j2", sheets=list(views.sheet_files(campaign)))

    @app.get("/sheets/{name}")
    def sheet(name: str):
        files = views.sheet_files(campaign)  # the name only selects among the files listed here
        if name not in files:
            raise StarletteHTTPException(404, f"no trial sheet {name!r}; see /sheets")
        resp = HTMLResponse(files[name].read_text(encoding="utf-8"))
        resp.headers["Content-Security-Policy"] = SHEET_CSP
        return resp

    @app.get("/static/{name}")
    def static(name: str):
        if name not in STATIC:
            raise StarletteHTTPException(404, "no such file")
        return Response(_static_source(name), media_type=STATIC[name][1])

    # added last, so it runs first: oversized bodies are refused before anything parses them
    app.add_middleware(BodyLimit, max_bytes=max_body_bytes)
    app.add_middleware(HeadAsGet)
    return app


async def _save_upload(upload, folder: Path) -> Path:
    """Write an uploaded log into ``folder`` under a safe name that keeps its suffixes (the format)."""
    name = Path(upload.filename or "log").name
    suffixes = "".join(s for s in Path(name).suffixes[-2:] if s.replace(".", "").isalnum())
    dest = folder / f"upload{suffixes}"
    with open(dest, "wb") as out:
        while chunk := await upload.read(1 << 20):
            out.write(chunk)
    return dest


def _row(campaign: Campaign, trial_id: str) -> Trial:
    try:
        return campaign.trial(trial_id)
    except CampaignError:
        raise StarletteHTTPException(404, f"no trial {trial_id!r} in this campaign") from None


def _headers(response: Response) -> None:
    for k, v in SECURITY_HEADERS.items():
        response.headers.setdefault(k, v)


def _bare(status: int, text: str) -> Response:
    resp = Response(text, status_code=status, media_type="text/plain")
    _headers(resp)
    return resp


def _without_label(message: str, label: str) -> str:
    """A field's message for the error summary, which names the field itself: without a leading quoted label."""
    quoted = f"“{label}”"
    return message[len(quoted):].lstrip(" :") if message.startswith(quoted) else message


def qr_markup(url: str | None) -> str:
    """Inline SVG of the QR code of ``url`` ('' when there is no address to show)."""
    if not url:
        return ""
    from markupsafe import Markup

    from .qr import qr_svg
    return Markup(qr_svg(url))


def _token_page() -> HTMLResponse:
    """The only page shown without the token: it says a token is needed and shows nothing else."""
    html = environment().get_template("serve/token.html.j2").render()
    resp = HTMLResponse(html, status_code=401)
    _headers(resp)
    return resp
