"""Parsing outcome values and checking them against the planned trial.

:func:`screen_outcome` is the one screening of the one write path
(:func:`sawbench.records.write_entries`): values typed at the terminal, imported from a
CSV, submitted by the form, measured by the applicator, computed from a log or produced
by the simulation all pass through it, so they are accepted and refused alike. Field
names, types and limits come from the field registry (:mod:`sawbench.trials.fields`).
"""
from __future__ import annotations

import math
import re
from typing import Any, Mapping

from ..errors import SawbenchError, brief
from ..trials.fields import STATUSES, TEXT_FIELDS, entered_names, fields_of
from ..trials.trial import TestName, Trial

_TRUE = {"true", "yes", "y", "1", "fell", "t"}
_FALSE = {"false", "no", "n", "0", "stood", "f"}


def parse_bool(text: Any, field: str) -> bool:
    """'yes'/'no', 'true'/'false', '1'/'0' (any case), or a bool, to bool."""
    if isinstance(text, bool):
        return text
    t = str(text).strip().lower()
    if t in _TRUE:
        return True
    if t in _FALSE:
        return False
    raise ValueError(f"{field}: expected yes/no (or true/false), got {brief(text)}")


#: A number as people type it: ASCII digits with at most one decimal point or decimal comma,
#: an optional exponent.
_NUMBER = re.compile(r"[+-]?([0-9]+([.,][0-9]*)?|[.,][0-9]+)([eE][+-]?[0-9]+)?")
#: Digits grouped in threes ("1.200", "1,200", "1 200", "12.500.000"): a grouping separator, or
#: (with one group) a decimal separator? Group 2 is the separator.
_GROUPED = re.compile(r"[+-]?[1-9][0-9]{0,2}(([.,]|\s)[0-9]{3})(\2[0-9]{3})*")
#: Grouped digits with a decimal part ("1.200,5", "1,200.5", "1 200,5").
_GROUPED_DECIMAL = re.compile(r"[+-]?[1-9][0-9]{0,2}(([.,]|\s)[0-9]{3})(\2[0-9]{3})*(?!\2)[.,][0-9]+")
#: Longest text read as a number; a longer one is refused without being echoed whole.
MAX_NUMBER_CHARS = 40


def _readings(t: str) -> list[tuple[str, float]]:
    """The ways to read grouped digits: [(text to type, value)], the decimal reading first
    (only when there is a single group after one point or comma)."""
    sign = "-" if t.startswith("-") else ""
    body = t.lstrip("+-")
    parts = re.split(r"[.,]|\s", body)
    out = []
    if len(parts) == 2 and not re.search(r"\s", body):
        decimals = parts[1].rstrip("0")
        out.append((f"{sign}{parts[0]}" + (f".{decimals}" if decimals else ""), float(f"{sign}{parts[0]}.{parts[1]}")))
    out.append((f"{sign}{''.join(parts)}", float(f"{sign}{''.join(parts)}")))
    return out


def parse_number(text: Any, field: str, integer: bool = False, minimum: float | None = None,
                 maximum: float | None = None) -> float | int:
    """A finite number from text (or a number); ``integer`` also refuses fractions.

    One rule for every entry path: ASCII digits only (Arabic-Indic or full-width digits are
    refused), a decimal point or a decimal comma ("0,25"), an optional exponent. Digits
    grouped in threes ("1.200", "1,200", "1 200") could be a grouping separator or a decimal
    one: refused as ambiguous, naming both readings to type, unless only one of them is a
    valid value of the field (a whole number for ``integer``, within ``minimum``..``maximum``).
    Digit separators ("1_0"), "inf", "nan", an exponent that overflows or underflows, and
    text longer than :data:`MAX_NUMBER_CHARS` are refused too.
    """
    if isinstance(text, bool):
        raise ValueError(f"{field}: expected a number, got {text!r}")
    if isinstance(text, (int, float)):
        v = float(text)
    else:
        t = str(text).strip()
        if len(t) > MAX_NUMBER_CHARS:
            raise ValueError(f"{field}: {brief(t, 20)} is too long for a number (more than {MAX_NUMBER_CHARS} "
                             "characters)")
        if any(ch.isdigit() and ch not in "0123456789" for ch in t):
            raise ValueError(f"{field}: {t!r} holds digits other than 0-9 (Arabic-Indic, full-width, ...); "
                             "type the number with the digits 0-9")
        if t.lower().lstrip("+-") in ("inf", "infinity", "nan"):
            raise ValueError(f"{field}: expected a finite number, got {text!r}")
        if _GROUPED.fullmatch(t):
            return _grouped(t, field, integer, minimum, maximum)
        if _GROUPED_DECIMAL.fullmatch(t):
            *groups, decimals = re.split(r"[.,]|\s", t)
            raise ValueError(f"{field}: {t!r} has a grouping separator; type {''.join(groups)}.{decimals}")
        if not _NUMBER.fullmatch(t):
            raise ValueError(f"{field}: expected a number, got {brief(text)}")
        v = float(t.replace(",", "."))
        mantissa = re.split("[eE]", t)[0]
        if v == 0 and re.search("[1-9]", mantissa):
            raise ValueError(f"{field}: {t!r} is too small to be stored (it would read as 0)")
    if not math.isfinite(v):
        raise ValueError(f"{field}: expected a finite number, got {brief(text, 20)}")
    if integer:
        if v != int(v):
            raise ValueError(f"{field}: expected a whole number, got {text!r}")
        return int(v)
    return v


def _grouped(t: str, field: str, integer: bool, minimum: float | None, maximum: float | None) -> float | int:
    """Grouped digits (see :func:`parse_number`): the one valid reading, or an error naming them."""
    readings = _readings(t)

    def valid(v: float) -> bool:
        return ((not integer or v == int(v)) and (minimum is None or v >= minimum)
                and (maximum is None or v <= maximum))

    fits = [(typed, v) for typed, v in readings if valid(v)]
    if len(fits) == 1 and len(readings) > 1:
        return int(fits[0][1]) if integer else fits[0][1]
    if len(readings) == 1:
        raise ValueError(f"{field}: {t!r} has a grouping separator; type {readings[0][0]}")
    options = " or ".join(typed for typed, _ in readings)
    raise ValueError(f"{field}: {t!r} is ambiguous (a decimal separator or a thousands separator?); type {options}")


def _parse_window(raw: Any, field: str) -> tuple[float, float]:
    from ..logs.energy import parse_window
    if not isinstance(raw, str):
        raw = ":".join(str(x) for x in raw)
    try:
        return parse_window(raw, field)
    except SawbenchError as exc:
        raise ValueError(str(exc)) from None


def parse_log_window(text: str | None, field: str = "log_window_s") -> tuple[float, float] | None:
    """A walking window typed as ``START:END`` seconds (None when blank); ``ValidationError`` naming ``field``."""
    from ..logs.energy import parse_window
    return parse_window(str(text).strip(), field) if text is not None and str(text).strip() else None


def parse_outcome(test: str, values: Mapping[str, Any], *, derived: bool = False) -> dict:
    """Parse ``{field: text or value}`` into typed values for ``test``; blank values are dropped.

    Accepts the outcome fields people enter and the text fields; ``derived`` also accepts
    the fields sawbench derives (from a log: work definition, log digest, window). Raises
    ``ValueError`` with one message per problem (each naming its field).
    """
    known = {f.name: f for f in fields_of(test) if f.entered or derived}
    out: dict[str, Any] = {}
    problems = []
    for key, raw in values.items():
        if raw is None or (isinstance(raw, str) and raw.strip() == ""):
            continue
        try:
            if key in ("notes", "operator"):
                out[key] = str(raw)
            elif key == "status":
                s = str(raw).strip().lower()
                if s not in STATUSES:
                    raise ValueError(f"status: expected one of {', '.join(STATUSES)}, got {brief(raw)}")
                out[key] = s
            elif key not in known:
                name = key if len(str(key)) <= 60 else brief(key)
                raise ValueError(f"{name}: not an outcome of a {test} trial; expected one of "
                                 f"{', '.join(entered_names(test))}")
            else:
                kind = known[key].kind
                if kind == "yesno":
                    out[key] = parse_bool(raw, key)
                elif kind in ("integer", "number"):
                    f = known[key]
                    out[key] = parse_number(raw, key, integer=kind == "integer", minimum=f.minimum,
                                            maximum=f.maximum)
                elif kind == "window":
                    out[key] = _parse_window(raw, key)
                else:
                    out[key] = str(raw)
        except ValueError as exc:
            problems.append(str(exc))
    if problems:
        raise ValueError("; ".join(problems))
    return out


def check_plausible(trial: Trial, outcome: dict) -> tuple[dict, list[str]]:
    """Check an outcome against its planned trial; derive values.

    Returns the (possibly completed) outcome and a list of *suspicions*: values that are
    possible but unlikely (a unit slip), which the caller refuses unless told to keep
    them. Hard impossibilities raise ``ValueError``.
    """
    out = dict(outcome)
    sus: list[str] = []
    if out.get("status", "done") != "done":
        return out, sus
    for f in fields_of(trial.test):
        v = out.get(f.name)
        if f.suspicious_above is not None and v is not None and v > f.suspicious_above:
            sus.append(f"{f.name} {v:g} {f.unit or ''} is implausible for a {trial.test} trial "
                       f"(more than {f.suspicious_above:g}; measured in the wrong unit?)".replace("  ", " "))
    if trial.test == TestName.ROTATION:
        commanded = trial.commanded_rotation_deg
        actual = out.get("actual_rotation_deg")
        if actual is not None:
            derived = actual - commanded
            if "angle_error_deg" in out and abs(out["angle_error_deg"] - derived) > 0.5:
                raise ValueError(
                    f"angle_error_deg {out['angle_error_deg']:g} disagrees with actual_rotation_deg {actual:g} "
                    f"minus the commanded {commanded:g} deg (= {derived:g}); give one of them")
            out["angle_error_deg"] = round(derived, 6)
            if abs(commanded) >= 20 and abs(math.degrees(actual) - commanded) < 0.2 * abs(commanded):
                sus.append(f"actual_rotation_deg {actual:g} looks like radians ({math.degrees(actual):.1f} deg); "
                           f"the commanded rotation is {commanded:g} deg")
        err = out.get("angle_error_deg")
        if err is not None and abs(err) > max(90.0, abs(commanded)):
            sus.append(f"angle_error_deg {err:g} is larger than the commanded rotation ({commanded:g} deg)")
    elif trial.is_walk:
        d = out.get("distance_m")
        dc = trial.commanded_distance_m or 0.0
        if d is not None:
            if d < 0:
                sus.append(f"distance_m {d:g} is negative: the distance is signed along the commanded direction, "
                           "so a negative value means the robot went backwards")
            elif dc > 0 and d > 3 * dc:
                sus.append(f"distance_m {d:g} m is more than 3x the commanded {dc:g} m (measured in cm or feet?)")
        work = out.get("positive_work_j")
        if work is not None and d is not None and d > 0 and work / d > 20000:
            sus.append(f"positive_work_j {work:g} J over {d:g} m is implausibly high")
    elif trial.test == TestName.PUSH:
        md = out.get("measured_duration_ms")
        if md is not None and (trial.duration_ms or 0) > 0 and md < 10:
            sus.append(f"measured_duration_ms {md:g} looks like seconds")
    return out, sus


def screen_outcome(trial: Trial, values: Mapping[str, Any], measured: Mapping[str, Any] | None = None
                   ) -> tuple[dict, list[str]]:
    """Parse and check everything a trial's record will hold: (outcome, suspicions).

    ``values`` are what a person gave (text or typed); ``measured`` what an instrument,
    a log or the simulation produced (derived fields allowed). Both are parsed and then
    checked together, so a measured value is as plausibility-checked as a typed one. A
    value given both ways must agree: exactly, or within the field's ``tolerance`` (then
    the typed value is kept and the measured one noted in ``notes``); beyond it the
    entry is refused, listing both. Unparsable or impossible values raise ``ValueError``.
    """
    typed = parse_outcome(trial.test, values)
    agree: list[str] = []
    if measured:
        got = parse_outcome(trial.test, measured, derived=True)
        if (trial.test == TestName.ROTATION and "angle_error_deg" in typed and "actual_rotation_deg" in got
                and "actual_rotation_deg" not in typed and "angle_error_deg" not in got):
            # a typed angle error meets a measured rotation: compare them as angle errors
            got["angle_error_deg"] = round(got.pop("actual_rotation_deg") - trial.commanded_rotation_deg, 6)
        tolerance = {f.name: f.tolerance for f in fields_of(trial.test)}
        clash = []
        for k in got:
            if k not in typed or k in TEXT_FIELDS or typed[k] == got[k]:
                continue
            tol = tolerance.get(k)
            numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (typed[k], got[k]))
            if tol is not None and numbers and abs(typed[k] - got[k]) <= tol:
                agree.append(f"{k}: typed {typed[k]:g}, measured {got[k]:g} (within {tol:g})")
            elif tol is not None and numbers:
                clash.append(f"{k}: typed {typed[k]:g} but measured {got[k]:g}, {abs(typed[k] - got[k]):g} apart "
                             f"(more than the tolerance of {tol:g}); check both, then give one of them")
            else:
                clash.append(f"{k}: typed {typed[k]!r} but measured {got[k]!r}; give one of them")
        if clash:
            raise ValueError("; ".join(clash))
        typed = {**got, **typed}  # within the tolerance the typed value stays, the measured one goes to the notes
    out, sus = check_plausible(trial, typed)
    if agree:
        note = "typed kept, measured agrees: " + "; ".join(agree)
        out["notes"] = (out["notes"] + " | " if out.get("notes") else "") + note
    return out, sus
