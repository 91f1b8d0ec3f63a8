"""A trial's page and its outcome form: showing it (``GET /trial/ID``) and storing it (``POST``).

Writes go through :func:`sawbench.records.record_trial` with the version the form was
rendered with, so a ``sawbench record`` process (or a second browser) writing the same
trial never has its entry silently overwritten: the form reports the conflict and shows
what was recorded. Every form carries a random ``submission_id``, stored with the records
it wrote (:meth:`sawbench.store.Store.submission`): a repeated POST (a retry, a double
tap, a replayed offline queue) stores nothing more and is answered as the first.
"""
from __future__ import annotations

import secrets
import tempfile
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote, unquote

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, JSONResponse, Response
from starlette.concurrency import run_in_threadpool

from ..errors import ValidationError
from ..records import RecordConflict, Store, record_trial
from ..records.outcome import parse_log_window
from ..store import DuplicateSubmission
from ..trials.trial import Trial
from . import forms
from .context import (
    LAST_COOKIE, OPERATOR_COOKIE, SUBMISSION_ID, answer_stored, context_of, flash_of, message, set_cookie,
)
from .pages import trial_row
from .security import CSRF_FIELD, MAX_FORM_FIELDS
from .trial_page import form_state, render_trial

router = APIRouter()


@router.get("/trial/{trial_id}", response_class=HTMLResponse)
def trial(request: Request, trial_id: str, done: str = "", undo: str = ""):
    """The trial's settings and its outcome form (a correction form when it has a record)."""
    campaign = context_of(request).campaign
    row = trial_row(campaign, trial_id)
    with Store.open(campaign.path) as store:
        versions = store.history(trial_id)
    current = versions[-1] if versions else None
    values, reason, mode = form_state(current, versions[-2] if len(versions) > 1 else None, undo)
    return render_trial(request, row, current, values, flash=flash_of(campaign, done) if done else None,
                        reason=reason, mode=mode, operator=unquote(request.cookies.get(OPERATOR_COOKIE, "")))


@dataclass
class Submitted:
    """A trial form as it arrived: its text fields and the uploaded log (if any)."""

    fields: dict[str, str]
    log: Path | None = None
    log_name: str | None = None
    wants_json: bool = False

    @property
    def submission_id(self) -> str:
        """The id the form carries (made by the server for a client that sent none)."""
        return self.fields["submission_id"]


@router.post("/trial/{trial_id}", response_class=HTMLResponse)
async def submit(request: Request, trial_id: str):
    """Store a trial's outcome (once per submission id) and go on to the next trial."""
    ctx = context_of(request)
    row = trial_row(ctx.campaign, trial_id)
    form = await request.form(max_files=1, max_fields=MAX_FORM_FIELDS,
                              max_part_size=request.app.state.max_body_bytes)
    try:
        fields, upload = _split_form(form)
        refused = _check_form(request, fields, upload)
        if refused is not None:
            return refused
        sub = Submitted(fields, wants_json="application/json" in request.headers.get("accept", ""))
        with tempfile.TemporaryDirectory(prefix="sawbench-upload-") as tmp:
            if upload is not None:
                sub.log, sub.log_name = await _save_upload(upload, Path(tmp)), Path(upload.filename).name
            return await run_in_threadpool(_record, request, row, sub)
    finally:
        await form.close()


def _split_form(form) -> tuple[dict[str, str], object | None]:
    """The form's text fields (a repeated one: the last wins, as with a repeated --set) and its log upload."""
    fields: dict[str, str] = {}
    upload = None
    for k, v in form.multi_items():
        if isinstance(v, str):
            fields[k] = v
        elif k != "log":
            fields["\0bad-upload"] = k
        elif v.filename:
            upload = v
    return fields, upload


def _check_form(request: Request, fields: dict[str, str], upload) -> Response | None:
    """The refusal of a form that cannot be stored at all (None: it can be tried)."""
    ctx = context_of(request)
    wants_json = "application/json" in request.headers.get("accept", "")
    if "\0bad-upload" in fields:
        return _refused(request, wants_json, 400, "Form refused", "Only a motor log can be uploaded with a trial's form.")
    if not ctx.csrf.valid(request.state.csrf_cookie, fields.get(CSRF_FIELD)):
        return _refused(request, wants_json, 403, "Form expired",
                        "This form could not be verified (it is old, or came from another site). "
                        "Open the trial again and re-enter the values.")
    sid = fields.get("submission_id", "")
    if sid and not SUBMISSION_ID.fullmatch(sid):
        return _refused(request, wants_json, 400, "Form refused",
                        "The form's submission id is malformed; open the trial again.")
    if not sid:  # a client that sends none (a script): one is made, so the confirmation can be shown
        fields["submission_id"] = secrets.token_urlsafe(16)
    with Store.open(ctx.campaign.path) as store:
        first = store.submission(fields["submission_id"])
    if first is not None:  # stored before: a retry, a double tap or a replayed queue
        return _stored(request, fields["submission_id"], wants_json)
    return None


def _record(request: Request, row: Trial, sub: Submitted) -> Response:
    """Store the submission through the one write path; a conflict or a refusal re-shows the form."""
    campaign = context_of(request).campaign
    fields = sub.fields
    try:
        expected = int(fields.get("version", ""))
        if expected < 0:
            raise ValueError
    except ValueError:
        return _refused(request, sub.wants_json, 400, "Form incomplete",
                        "The form lacks the version it was opened with; open the trial again.")
    reason = fields.get("reason", "")
    values = {k: v for k, v in fields.items() if k not in forms.META_FIELDS and k != "log_window_s"}
    with Store.open(campaign.path) as store:
        current = store.latest(row.trial_id)
        first = store.submission(sub.submission_id)
    if first is not None:  # a parallel request with the same id stored it meanwhile: answered as that one
        return _stored(request, sub.submission_id, sub.wants_json)
    if (current.version if current else 0) != expected:
        return _conflict(request, row, sub, current, values)
    try:
        window = parse_log_window(fields.get("log_window_s", "").strip())
        if window is not None and sub.log is None:
            raise ValidationError("log_window_s: a walking window goes with a motor log; choose the log file")
        record_trial(campaign, row.trial_id, values, reason=reason or None, expected_version=expected,
                     allow_suspicious=fields.get("allow_suspicious", "") in ("1", "on", "yes", "true"),
                     log=sub.log, window_s=window, submission_id=sub.submission_id)
    except DuplicateSubmission:  # the same submission, stored meanwhile by a parallel request
        return _stored(request, sub.submission_id, sub.wants_json)
    except (RecordConflict, ValidationError) as exc:
        # recorded between our check and the write: by a parallel request with this very
        # submission (answered as that one), or by someone else (the conflict page). A record
        # stored meanwhile can also surface as a validation error (a new version needs a reason).
        with Store.open(campaign.path) as store:
            first = store.submission(sub.submission_id)
            now = store.latest(row.trial_id)
        if first is not None:
            return _stored(request, sub.submission_id, sub.wants_json)
        if isinstance(exc, RecordConflict):
            return _conflict(request, row, sub, exc.current, values)
        if (now.version if now else 0) != expected:
            return _conflict(request, row, sub, now, values)
        return _invalid(request, row, sub, current, values, exc)
    return _stored(request, sub.submission_id, sub.wants_json, operator=values.get("operator", ""), trial=row)


def _stored(request: Request, submission_id: str, wants_json: bool, *, operator: str = "",
            trial: Trial | None = None) -> Response:
    """The answer to a stored submission: the next trial (a redirect), or its confirmation as JSON."""
    if wants_json:
        resp: Response = JSONResponse({"result": "stored", **(flash_of(context_of(request).campaign, submission_id)
                                                              or {"submission_id": submission_id})})
    else:
        resp = answer_stored(submission_id)
    if trial is not None:  # the controller-change banner compares with what this browser recorded last
        set_cookie(request, resp, LAST_COOKIE, quote(trial.trial_id, safe=""), max_age=180 * 24 * 3600)
    if operator.strip():
        set_cookie(request, resp, OPERATOR_COOKIE, quote(operator.strip()[:100]))
    return resp


def _refused(request: Request, wants_json: bool, status: int, title: str, text: str) -> Response:
    """A refusal of the whole form (no field to point at), as a page or as JSON."""
    if wants_json:
        return JSONResponse({"result": "refused", "status": status, "title": title, "problems": [text]},
                            status_code=status)
    return message(request, status, title, text)


def _conflict(request: Request, row: Trial, sub: Submitted, current, values: dict) -> Response:
    """The trial was recorded since the form was opened: nothing stored; show what is recorded now."""
    if sub.wants_json:
        from . import views
        return JSONResponse({"result": "refused", "status": 409, "title": "Recorded meanwhile",
                             "problems": [f"this trial was recorded meanwhile (now version "
                                          f"{current.version if current else 0}); nothing was stored"],
                             "current": views.record_view(current) if current else []}, status_code=409)
    labels = forms.labels_of(row.test)
    return render_trial(request, row, current, values, status=409, conflict=current,
                        submitted=[(labels.get(k, k), v) for k, v in values.items() if v.strip()],
                        reason=sub.fields.get("reason", ""), operator=values.get("operator", ""))


def _invalid(request: Request, row: Trial, sub: Submitted, current, values: dict, exc: ValidationError) -> Response:
    """The write path refused the values: the form again, each message next to its field."""
    reason = sub.fields.get("reason", "")
    if sub.log is not None and str(sub.log) in str(exc):  # the log itself: at its input, under its own name
        errors = forms.FormErrors()
        errors.add("log", str(exc).replace(str(sub.log), str(sub.log_name)).replace("\n  - ", "; "))
    else:
        errors = forms.explain(row, values, exc, correction=current is not None and current.status != "pending",
                               reason=reason)
    if sub.wants_json:
        labels = forms.labels_of(row.test)
        problems = [f"{labels.get(name, name)}: {m}" for name, msgs in errors.fields.items() for m in msgs]
        return JSONResponse({"result": "refused", "status": 422, "title": "Not saved",
                             "problems": problems + errors.general}, status_code=422)
    return render_trial(request, row, current, values, status=422, errors=errors, reason=reason,
                        operator=values.get("operator", ""))


async def _save_upload(upload, folder: Path) -> Path:
    """Write an uploaded log into ``folder`` under a safe name that keeps its suffixes (the format)."""
    name = Path(upload.filename or "log").name
    suffixes = "".join(s for s in Path(name).suffixes[-2:] if s.replace(".", "").isalnum())
    dest = folder / f"upload{suffixes}"
    with open(dest, "wb") as out:
        while chunk := await upload.read(1 << 20):
            out.write(chunk)
    return dest

