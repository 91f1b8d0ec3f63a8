"""The outcome form of a trial, generated from the record models, and its error messages.

The form adds no validation of its own: what it submits goes through the one write
path (:func:`sawbench.records.write_entries`), like ``record --set``, the interactive
walk and the CSV import, so all of them accept and refuse the same values. This module
only (a) describes the inputs, from the field registry (:mod:`sawbench.trials.fields`:
types, labels, hints and limits declared on the record models), and (b) places a
refusal's messages next to the fields they concern, re-running the same parse and
plausibility functions one field at a time (as the interactive walk does) to find out
which field each message belongs to.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import re
from typing import Mapping

from ..errors import ValidationError
from ..records.outcome import parse_outcome, screen_outcome
from ..trials.fields import STATUSES, TEXT_FIELDS, entered_fields
from ..trials.trial import Trial

#: Form fields that are not outcome values (handled by the app itself).
META_FIELDS = ("csrf", "version", "reason", "allow_suspicious", "submission_id")


@dataclass
class FormField:
    """One input of the outcome form."""

    name: str
    label: str
    kind: str                 # "yesno" | "integer" | "number" | "text" | "status"
    required: bool            # needed for a "done" trial (the record model refuses it missing)
    primary: bool             # asked by the interactive walk (shown first, large)
    hint: str = ""
    value: str = ""
    choices: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    accept: str = ""          # file types of a file input
    words: dict[str, str] = field(default_factory=dict)  # how each choice is shown

    @property
    def input_mode(self) -> str:
        """The on-screen keyboard a phone should offer."""
        return {"integer": "numeric", "number": "decimal"}.get(self.kind, "text")


def outcome_fields(test: str, values: Mapping[str, str] | None = None) -> list[FormField]:
    """The outcome inputs of a ``test`` trial: the ones the interactive walk asks first, in its order.

    Every field people enter is offered (the CSV import accepts them all); kinds, labels,
    hints and limits come from the field registry.
    """
    values = values or {}
    ordered = sorted(entered_fields(test), key=lambda f: f.ask is None)  # stable: declaration order within
    out = []
    for f in ordered:
        hint = "; ".join(x for x in (f.hint, f.limits_text if f.kind in ("number", "integer") else "") if x)
        out.append(FormField(name=f.name, label=f.title, kind=f.kind, required=f.ask == "required",
                             primary=f.ask is not None, hint=hint, value=str(values.get(f.name, "") or ""),
                             choices=["yes", "no"] if f.kind == "yesno" else []))
    return out


#: The file types a motor log can have (see docs/logs.md).
LOG_ACCEPT = ".csv,.csv.gz,.parquet,.pkl,.pickle"


def log_fields(trial: Trial, values: Mapping[str, str] | None = None) -> list[FormField]:
    """The motor-log upload and its walking window, for walks that measure energy (else none).

    The write path computes the energy fields from the uploaded log, as it does for
    ``record --log``.
    """
    if not trial.takes_energy:
        return []
    values = values or {}
    return [
        FormField("log", "Motor log of the walk (for the energy)", "file", False, False,
                  hint="CSV, Parquet or a roadrunner pickle; the energy is computed from it", accept=LOG_ACCEPT),
        FormField("log_window_s", "Walking window of the log (s)", "text", False, False,
                  hint="START:END, e.g. 2.0:12.0; blank: from the log's command column",
                  value=str(values.get("log_window_s") or "")),
    ]


#: The statuses a person picks on the form ("not run" is the stop rule's; offered only to keep it in a correction).
STATUS_WORDS = {"done": "done", "aborted": "aborted", "invalid": "invalid", "not_run": "not run"}


def status_field(values: Mapping[str, str] | None = None) -> FormField:
    """The status choice (done / aborted / invalid), shown as buttons next to the outcome."""
    values = values or {}
    return FormField("status", "Status", "status", False, False, value=str(values.get("status") or "done"),
                     choices=list(STATUSES), words=STATUS_WORDS)


def text_fields(values: Mapping[str, str] | None = None, default_operator: str = "") -> list[FormField]:
    """Operator and notes inputs."""
    values = values or {}
    return [
        FormField("operator", "Operator", "text", False, False, value=str(values.get("operator") or default_operator)),
        FormField("notes", "Notes", "text", False, False, value=str(values.get("notes") or "")),
    ]


def record_values(record) -> dict[str, str]:
    """A stored record's outcome as form text (to prefill a correction)."""
    out = {}
    for name in [f.name for f in entered_fields(record.test)] + list(TEXT_FIELDS):
        v = getattr(record, name, None)
        if v is None:
            continue
        out[name] = ("yes" if v else "no") if isinstance(v, bool) else f"{v:g}" if isinstance(v, float) else str(v)
    return out


@dataclass
class FormErrors:
    """A refusal, split into messages per field and messages about the whole form."""

    fields: dict[str, list[str]] = field(default_factory=dict)
    general: list[str] = field(default_factory=list)
    suspicious: bool = False

    def add(self, name: str | None, message: str) -> None:
        """Attach ``message`` to field ``name`` (or to the form when ``name`` is None)."""
        if name is None:
            self.general.append(message)
        else:
            self.fields.setdefault(name, []).append(message)

    def __bool__(self) -> bool:
        return bool(self.fields or self.general)


def _owner(message: str, names: list[str]) -> tuple[str | None, str]:
    """The field a message is about: the one it starts with, else the first one it names."""
    for n in sorted(names, key=len, reverse=True):
        if message.startswith(n + ":"):
            return n, message[len(n) + 1:].strip()
        if message.startswith(n + " "):
            return n, message
    for n in sorted(names, key=len, reverse=True):
        if n in message.split() or f" {n}," in message or message.endswith(f" {n}"):
            return n, message
    return None, message


def labels_of(test: str) -> dict[str, str]:
    """Field name -> the label the form shows, for every input of a ``test`` trial's form."""
    out = {f.name: f.title for f in entered_fields(test)}
    out.update({"status": "Status", "operator": "Operator", "notes": "Notes", "reason": "Reason for the correction",
                "log": "Motor log", "log_window_s": "Walking window"})
    return out


def in_words(test: str, message: str) -> str:
    """A refusal's message in the form's words: field labels instead of field names.

    "a done push trial needs fell" becomes "“Did it fall?” is needed for a trial that was
    run: choose one (or set Status to aborted if it was not finished)".
    """
    labels = labels_of(test)
    m = re.fullmatch(r"(?:record:\s*)?a done \w+ trial needs (.+)", message.strip())
    if m:
        names = [n.strip() for n in m.group(1).split(",")]
        quoted = " and ".join(f"“{labels.get(n, n)}”" for n in names)
        return (f"{quoted} {'need answers' if len(names) > 1 else 'needs an answer'}: the trial was done "
                "(or set Status to aborted if it was not finished)")
    if "correction" in message and "reason" in message:
        return "This trial already has a record: write why you are changing it in “Reason for the correction”"
    for name in sorted(labels, key=len, reverse=True):
        message = re.sub(rf"(?<![\w.]){re.escape(name)}(?![\w])", f"“{labels[name]}”", message)
    return message


def explain(row: Trial, values: Mapping[str, str], exc: ValidationError, *,
            correction: bool, reason: str) -> FormErrors:
    """Place the messages of a refusal by the write path next to their fields, in the form's words.

    ``values`` are the outcome texts that were submitted; ``exc`` is the refusal.
    """
    errors = _explain(row, values, exc, correction=correction, reason=reason)
    errors.fields = {k: [in_words(row.test, m) for m in v] for k, v in errors.fields.items()}
    errors.general = [in_words(row.test, m) for m in errors.general]
    return errors


def _explain(row: Trial, values: Mapping[str, str], exc: ValidationError, *,
             correction: bool, reason: str) -> FormErrors:
    test = row.test
    names = [f.name for f in entered_fields(test)] + list(TEXT_FIELDS) + ["log_window_s", "log"]
    errors = FormErrors()
    # 1. unparsable values, one field at a time (parse_outcome reports fields independently)
    for key, raw in values.items():
        try:
            parse_outcome(test, {key: raw})
        except ValueError as e:
            owner, msg = _owner(str(e), names)
            errors.add(owner if owner == key else None, msg if owner == key else str(e))
    if errors and str(values.get("status", "") or "done").strip().lower() == "done":
        # and, with them, the outcomes a done trial lacks (the model would say so next): every problem at once
        for f in entered_fields(test):
            if f.ask == "required" and not str(values.get(f.name, "") or "").strip():
                errors.add(f.name, f"a done {test} trial needs {f.name}")
    # 2. impossible or suspicious combinations, as the write path checks them
    if not errors:
        try:
            _, suspicions = screen_outcome(row, values)
        except ValueError as e:
            owner, _ = _owner(str(e), names)
            errors.add(owner, str(e))
        else:
            for s in suspicions:
                owner, _ = _owner(s, names)
                errors.add(owner, s + " (check the units)")
            errors.suspicious = bool(suspicions)
    # 3. a correction without a reason (the write path's rule, placed at the reason field)
    if not errors and correction and not reason.strip():
        errors.add("reason", "this trial already has a record: a correction needs a reason")
    # 4. the record model's own checks (ranges, required outcomes)
    if not errors:
        for p in exc.problems:
            owner, msg = _owner(p, names)
            if owner is None and p.startswith("record:"):
                owner, msg = _owner(p.removeprefix("record:").strip(), names)
            errors.add(owner, msg)
    if not errors:
        errors.add(None, str(exc).split(": ", 1)[-1])
    return errors


def without_label(message: str, label: str) -> str:
    """A field's message for the error summary, which names the field itself: without a leading quoted label."""
    quoted = f"“{label}”"
    return message[len(quoted):].lstrip(" :") if message.startswith(quoted) else message
