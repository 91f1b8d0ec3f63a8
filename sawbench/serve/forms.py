"""The outcome form of a trial, generated from the record models, and its error messages.

The form adds no validation of its own: what it submits goes through
:func:`sawbench.records.prepare_record`, the path of ``record --set``, the interactive
walk and the CSV import, so all of them accept and refuse the same values. This module
only (a) describes the inputs, from ``OUTCOME_FIELDS`` and the pydantic field types and
bounds of the record models, and (b) places a refusal's messages next to the fields
they concern, re-running the same parse and plausibility functions one field at a time
(as the interactive walk does) to find out which field each message belongs to.
"""
from __future__ import annotations

import types
import typing
from dataclasses import dataclass, field
from typing import Any, Mapping

from ..errors import ValidationError
from ..records import OUTCOME_FIELDS, RECORD_TYPES
from ..records.outcome import STATUSES, parse_outcome, screen_outcome
from ..records.session import QUESTIONS

#: Form fields that are not outcome values (handled by the app itself).
META_FIELDS = ("csrf", "version", "reason", "allow_suspicious")
#: Free-text fields the form offers next to the outcome fields (accepted by parse_outcome).
TEXT_FIELDS = ("status", "operator", "notes")

_UNITS = {"_deg": "deg", "_m": "m", "_n": "N", "_ms": "ms", "_j": "J", "_s": "s"}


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

    @property
    def input_mode(self) -> str:
        """The on-screen keyboard a phone should offer."""
        return {"integer": "numeric", "number": "decimal"}.get(self.kind, "text")


def _base_type(annotation) -> type:
    """``Optional[X]`` -> ``X`` (the record models wrap every outcome in Optional)."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return args[0] if len(args) == 1 else str
    return annotation


def _bounds(info) -> tuple[float | None, float | None]:
    lo = hi = None
    for m in info.metadata:
        lo = getattr(m, "ge", lo) if getattr(m, "ge", None) is not None else lo
        hi = getattr(m, "le", hi) if getattr(m, "le", None) is not None else hi
    return lo, hi


def _humanize(name: str) -> str:
    for suffix, unit in _UNITS.items():
        if name.endswith(suffix):
            return f"{name[: -len(suffix)].replace('_', ' ').capitalize()} ({unit})"
    return name.replace("_", " ").capitalize()


def outcome_fields(test: str, values: Mapping[str, str] | None = None) -> list[FormField]:
    """The outcome inputs of a ``test`` trial, in the order the interactive walk asks them.

    Types and bounds come from the record model (``RECORD_TYPES[test]``); labels from the
    interactive walk's questions where it asks the field; every field of
    ``OUTCOME_FIELDS[test]`` is offered (the CSV import accepts them all).
    """
    values = values or {}
    model = RECORD_TYPES[test]
    asked = {name: (text, optional) for name, text, optional in QUESTIONS.get(test, [])}
    out = []
    for name in sorted(OUTCOME_FIELDS[test], key=lambda n: (n not in asked, list(asked).index(n) if n in asked else 0)):
        info = model.model_fields[name]
        base = _base_type(info.annotation)
        kind = "yesno" if base is bool else "integer" if base is int else "number" if base is float else "text"
        lo, hi = _bounds(info)
        hint = f"{lo:g} to {hi:g}" if lo is not None and hi is not None else ""
        text, optional = asked.get(name, (None, True))
        if text is None:
            text = _humanize(name) + " (blank if not measured)"
        out.append(FormField(name=name, label=text, kind=kind, required=not optional, primary=name in asked,
                             hint=hint, value=str(values.get(name, "") or ""),
                             choices=["yes", "no"] if kind == "yesno" else []))
    return out


def text_fields(values: Mapping[str, str] | None = None, default_operator: str = "") -> list[FormField]:
    """Status, operator and notes inputs."""
    values = values or {}
    return [
        FormField("status", "Status", "status", False, False, value=str(values.get("status") or "done"),
                  choices=list(STATUSES)),
        FormField("operator", "Operator", "text", False, False, value=str(values.get("operator") or default_operator)),
        FormField("notes", "Notes", "text", False, False, value=str(values.get("notes") or "")),
    ]


def record_values(record) -> dict[str, str]:
    """A stored record's outcome as form text (to prefill a correction)."""
    out = {}
    for name in OUTCOME_FIELDS[record.test] + ["status", "operator", "notes"]:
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


def explain(row: Mapping[str, Any], values: Mapping[str, str], exc: ValidationError, *,
            correction: bool, reason: str) -> FormErrors:
    """Place the messages of a refusal by ``prepare_record`` next to their fields.

    ``values`` are the outcome texts that were submitted; ``exc`` is the refusal.
    """
    test = row["test"]
    names = list(OUTCOME_FIELDS[test]) + list(TEXT_FIELDS)
    errors = FormErrors()
    # 1. unparsable values, one field at a time (parse_outcome reports fields independently)
    for key, raw in values.items():
        try:
            parse_outcome(test, {key: raw})
        except ValueError as e:
            owner, msg = _owner(str(e), names)
            errors.add(owner if owner == key else None, msg if owner == key else str(e))
    # 2. impossible or suspicious combinations, as prepare_record checks them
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
    # 3. a correction without a reason (prepare_record's rule, placed at the reason field)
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
