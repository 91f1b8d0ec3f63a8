"""The field registry: every outcome field, status and text field, derived from the record models.

The record models (:mod:`sawbench.trials.models`) declare each outcome with
:func:`~sawbench.trials.models.outcome`; this module turns those declarations into
:class:`OutcomeField` descriptions (type, unit, label, hint, limits, who needs it). The CSV
template, the importer, the interactive walk, the form, the export and the report read
them from here and define no field list of their own.
"""
from __future__ import annotations

import types
import typing
from dataclasses import dataclass
from functools import lru_cache
from typing import get_args

from .models import OUTCOME_KEY, RECORD_TYPES, Status
from .trial import TESTS

#: Every status a record can have.
RECORD_STATUSES: tuple[str, ...] = get_args(Status)
RUN = "done"                      # run; counts in every metric
NOT_RUN = "not_run"               # skipped by the stop rule; shown, never counted as a failure
EXCLUDED = ("aborted", "invalid")  # recorded but unusable; shown and excluded
PENDING = "pending"               # to run: no record yet, or a record withdrawn (a stop-rule skip undone)
#: The statuses people enter, in the order they see them (``pending`` is written by the stop rule only).
STATUSES: tuple[str, ...] = tuple(s for s in RECORD_STATUSES if s != PENDING)
#: Every status a planned trial can show, for progress tables.
PROGRESS_STATUSES: tuple[str, ...] = (RUN, PENDING, NOT_RUN) + EXCLUDED
#: Free-text fields every entry path accepts next to the outcome fields.
TEXT_FIELDS: tuple[str, ...] = ("status", "operator", "notes")

#: Input kinds, from the model's Python type.
KINDS = {bool: "yesno", int: "integer", float: "number", str: "text"}


@dataclass(frozen=True)
class OutcomeField:
    """One outcome field of one test, as declared on its record model."""

    name: str
    test: str
    kind: str                  # "yesno" | "integer" | "number" | "text" | "window"
    label: str
    unit: str | None
    hint: str
    ask: str | None            # "required" | "optional" when the interactive walk asks it, else None
    required: bool             # a done record of this test must carry it
    entered: bool              # typed by people (False: derived by sawbench from a log)
    minimum: float | None
    maximum: float | None
    suspicious_above: float | None
    tolerance: float | None = None   # allowed typed-vs-logged difference (None: must be equal)
    sheet: str | None = None         # header of its writing box on the printed sheets (None: no box)

    @property
    def title(self) -> str:
        """Label with unit, e.g. "Drift of the furthest foot outside the circle (m)"."""
        return f"{self.label} ({self.unit})" if self.unit else self.label

    @property
    def prompt(self) -> str:
        """The question of the interactive walk, e.g. "Did it fall? (yes or no)"."""
        return self.title + (f" ({self.hint})" if self.hint else "")

    @property
    def limits_text(self) -> str:
        """"0 to 100"-style text of the hard limits ('' when unbounded)."""
        if self.minimum is not None and self.maximum is not None:
            return f"{self.minimum:g} to {self.maximum:g}"
        if self.minimum is not None:
            return f"at least {self.minimum:g}"
        return ""


def _base_type(annotation) -> type:
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return _base_type(args[0]) if len(args) == 1 else str
    return origin or annotation


def _limits(info) -> tuple[float | None, float | None]:
    lo = hi = None
    for m in info.metadata:
        if getattr(m, "ge", None) is not None:
            lo = float(m.ge)
        if getattr(m, "le", None) is not None:
            hi = float(m.le)
    return lo, hi


@lru_cache(maxsize=None)
def fields_of(test: str) -> tuple[OutcomeField, ...]:
    """Every outcome field of ``test`` trials, in declaration order (entered and derived)."""
    if test not in RECORD_TYPES:
        raise KeyError(f"unknown test {test!r}; expected one of {', '.join(TESTS)}")
    out = []
    for name, info in RECORD_TYPES[test].model_fields.items():
        meta = (info.json_schema_extra or {}).get(OUTCOME_KEY) if isinstance(info.json_schema_extra, dict) else None
        if meta is None:
            continue
        base = _base_type(info.annotation)
        lo, hi = _limits(info)
        out.append(OutcomeField(
            name=name, test=test, kind="window" if base is tuple else KINDS.get(base, "text"),
            label=meta["label"], unit=meta["unit"], hint=meta["hint"], ask=meta["ask"],
            required=test in meta["required_for"], entered=meta["entered"], minimum=lo, maximum=hi,
            suspicious_above=meta["suspicious_above"], tolerance=meta.get("tolerance"), sheet=meta.get("sheet")))
    return tuple(out)


def entered_fields(test: str) -> tuple[OutcomeField, ...]:
    """The outcome fields people enter for ``test`` (CSV columns, form inputs, ``--set`` names)."""
    return tuple(f for f in fields_of(test) if f.entered)


def entered_names(test: str) -> list[str]:
    """Names of :func:`entered_fields`."""
    return [f.name for f in entered_fields(test)]


def sheet_fields(test: str) -> tuple[OutcomeField, ...]:
    """The fields the printed trial sheets of ``test`` have a writing box for, in declaration order."""
    return tuple(f for f in fields_of(test) if f.sheet)


def asked_fields(test: str) -> tuple[OutcomeField, ...]:
    """The fields the interactive walk asks, in the order it asks them."""
    return tuple(f for f in fields_of(test) if f.ask)


def _union(names_per_test) -> list[str]:
    out: list[str] = []
    for names in names_per_test:
        out += [n for n in names if n not in out]
    return out


#: The outcome fields people enter, per test.
OUTCOME_FIELDS: dict[str, list[str]] = {t: entered_names(t) for t in TESTS}
#: Every outcome column of a record (entered and derived), over all tests, in declaration order.
OUTCOME_COLUMNS: list[str] = _union([f.name for f in fields_of(t)] for t in TESTS)
#: Inputs of an entry that are not record fields: a trial's log (a path, relative to the CSV
#: file in an import), its window START:END in seconds (blank: from the log's command column or
#: topic) and the log-format YAML describing its layout, topics or pose source (a path, relative
#: likewise); the write path measures the outcomes from them.
LOG_INPUTS: tuple[str, ...] = ("log", "log_window_s", "log_format")
#: Columns of the results.csv template that `record --import` reads back.
RESULT_COLUMNS: list[str] = (["trial_id", "test", "controller", "condition_id", "repeat", "status"]
                             + _union(OUTCOME_FIELDS[t] for t in TESTS) + ["operator", "notes"] + list(LOG_INPUTS))
#: Outcome columns the report needs per test (a done record carries them).
REQUIRED_OUTCOMES: dict[str, tuple[str, ...]] = {t: tuple(f.name for f in fields_of(t) if f.required)
                                                 for t in TESTS}
