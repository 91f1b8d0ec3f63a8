"""What a trial's page shows: its settings, the banners above the form, and the form's inputs."""
from __future__ import annotations

import secrets
from dataclasses import dataclass
from urllib.parse import unquote

from fastapi import Request
from fastapi.responses import HTMLResponse

from ..records.controller_change import controller_change, last_recorded, trial_or_none
from ..trials.trial import Trial
from . import forms, views
from .context import LAST_COOKIE, context_of, current_scope, page

#: The reason filled in on a re-run of an aborted trial.
RERUN_REASON = "re-run after abort"


def form_state(current, earlier=None, undo: str = "") -> tuple[dict, str, str]:
    """(values, reason, mode) the trial's form opens with, given its current record and the one before.

    ``undo`` (a version number): a correction back to the version before (or of the values,
    for a first record); an aborted trial's form is its re-run, a pending one's its run.
    """
    if current is None:
        return {}, "", ""
    if undo == str(current.version):
        values = forms.record_values(earlier if earlier is not None else current)
        return values, f"undo of version {current.version}: entered by mistake", "undo"
    if current.status in ("aborted", "pending"):
        return {}, RERUN_REASON if current.status == "aborted" else "", "rerun"
    return forms.record_values(current), "", ""


def form_inputs(row: Trial, values: dict, errors: forms.FormErrors, operator: str = "") -> dict:
    """The inputs of the trial's form with their values and messages, and the error summary in field order."""
    outcome = forms.outcome_fields(row.test, values)
    status_input = forms.status_field(values)
    extra = forms.text_fields(values, default_operator=operator)
    log_inputs = forms.log_fields(row, values)
    for f in outcome + [status_input] + extra + log_inputs:
        f.errors = errors.fields.get(f.name, [])
    labels = forms.labels_of(row.test)
    summary = [(name, labels.get(name, name), forms.without_label(msg, labels.get(name, name)))
               for name, msgs in errors.fields.items() for msg in msgs]
    order = [f.name for f in outcome if f.primary] + ["status", "reason"] + [
        f.name for f in outcome if not f.primary] + [f.name for f in log_inputs + extra]
    summary.sort(key=lambda x: order.index(x[0]) if x[0] in order else len(order))
    return dict(primary=[f for f in outcome if f.primary], secondary=[f for f in outcome if not f.primary],
                status_input=status_input, extra=extra, log_inputs=log_inputs, errors=errors, summary=summary,
                first_bad=summary[0][0] if summary else "", reason_errors=errors.fields.get("reason", []))


@dataclass(frozen=True)
class PageFacts:
    """What a trial's page shows about the whole campaign (computed once for many pages)."""

    n_pending: int                      # trials left to run in the scope
    latest: Trial | None                # the trial recorded last in the campaign
    device: Trial | None                # the trial recorded last from this browser


def page_facts(request: Request) -> PageFacts:
    """The :class:`PageFacts` of a request: its scope's queue, the campaign's last record, its browser's."""
    campaign = context_of(request).campaign
    _, n_pending = views.next_pending(campaign, current_scope(request))
    device = trial_or_none(campaign, unquote(request.cookies.get(LAST_COOKIE, "")))
    return PageFacts(n_pending, last_recorded(campaign), device)


def render_trial(request: Request, row: Trial, current, values: dict, *, status: int = 200,
                 errors: forms.FormErrors | None = None, conflict=None, flash=None, reason: str = "",
                 operator: str = "", submitted: list | None = None, mode: str = "",
                 facts: PageFacts | None = None) -> HTMLResponse:
    """The trial's page: the card, the banners, the current record and the (correction) form.

    ``facts``: the campaign-wide facts, when rendering many pages at once (else computed).
    """
    campaign = context_of(request).campaign
    facts = facts or page_facts(request)
    inputs = form_inputs(row, values, errors or forms.FormErrors(), operator)
    return page(request, "trial.html.j2", status=status, row=row, settings=views.trial_settings(campaign, row),
                procedure=views.procedure_text(campaign, row), stop_rule=views.stop_rule_of(campaign, row),
                stop_rule_here=views.stop_rule_here(campaign, row), current=current,
                current_view=views.record_view(current) if current else [],
                version=current.version if current else 0, status_words=forms.STATUS_WORDS, reason=reason,
                conflict=conflict, submitted=submitted or [], flash=flash, total=len(campaign.schedule),
                n_pending=facts.n_pending, switch=controller_change(row, facts.device, facts.latest),
                campaign_last=facts.latest, mode=mode, submission_id=secrets.token_urlsafe(16),
                energy=views.energy_state(row, current), **inputs)
