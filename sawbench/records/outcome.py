"""Parsing typed or imported outcome values and checking them against the trial.

The same functions serve ``record --set``, the interactive walk, the CSV import and the
browser form, so all of them accept and refuse exactly the same values.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from .models import OUTCOME_FIELDS

_TRUE = {"true", "yes", "y", "1", "fell", "t"}
_FALSE = {"false", "no", "n", "0", "stood", "f"}
STATUSES = ("done", "not_run", "aborted", "invalid")
#: Free-text fields accepted next to the outcome fields.
TEXT_FIELDS = ("notes", "status", "operator")


def parse_bool(text: str, field: str) -> bool:
    """'yes'/'no', 'true'/'false', '1'/'0' (any case) to bool."""
    t = str(text).strip().lower()
    if t in _TRUE:
        return True
    if t in _FALSE:
        return False
    raise ValueError(f"{field}: expected yes/no (or true/false), got {text!r}")


def parse_number(text: Any, field: str, integer: bool = False) -> float | int:
    """A finite number from text; ``integer`` also refuses fractions."""
    try:
        v = float(str(text).strip().replace(",", "."))
    except ValueError:
        raise ValueError(f"{field}: expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{field}: expected a finite number, got {text!r}")
    if integer:
        if v != int(v):
            raise ValueError(f"{field}: expected a whole number, got {text!r}")
        return int(v)
    return v


def parse_outcome(test: str, values: Mapping[str, Any]) -> dict:
    """Parse ``{field: text}`` into typed values for ``test``; blank values are dropped.

    Raises ``ValueError`` with one line per problem (field named) for unknown fields and
    unparsable values.
    """
    allowed = OUTCOME_FIELDS[test]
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
                    raise ValueError(f"status: expected one of {', '.join(STATUSES)}, got {raw!r}")
                out[key] = s
            elif key not in allowed:
                raise ValueError(f"{key}: not an outcome of a {test} trial; expected one of {', '.join(allowed)}")
            elif key == "fell":
                out[key] = raw if isinstance(raw, bool) else parse_bool(raw, key)
            elif key == "steps_taken":
                out[key] = parse_number(raw, key, integer=True)
            else:
                out[key] = parse_number(raw, key)
        except ValueError as exc:
            problems.append(str(exc))
    if problems:
        raise ValueError("; ".join(problems))
    return out


def _f(row: Mapping, key: str) -> float:
    v = row.get(key, "")
    return float(v) if v not in ("", None) else float("nan")


def check_plausible(row: Mapping, outcome: dict) -> tuple[dict, list[str]]:
    """Check an outcome against its planned trial; derive values.

    Returns the (possibly completed) outcome and a list of *suspicions*: values that are
    possible but unlikely (a unit slip), which the caller refuses unless told to keep
    them. Hard impossibilities raise ``ValueError``.
    """
    out = dict(outcome)
    sus: list[str] = []
    test = row["test"]
    if out.get("status", "done") != "done":
        return out, sus
    if test == "rotation":
        commanded = math.degrees(_f(row, "omega_rad_s") * _f(row, "duration_s"))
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
        drift = out.get("drift_m")
        if drift is not None and drift > 5.0:
            sus.append(f"drift_m {drift:g} m is implausible for in-place rotation (measured in cm?)")
    elif test in ("velocity", "energy"):
        d = out.get("distance_m")
        dc = _f(row, "commanded_distance_m")
        if d is not None:
            if d < 0:
                sus.append(f"distance_m {d:g} is negative: the distance is signed along the commanded direction, "
                           "so a negative value means the robot went backwards")
            elif dc > 0 and d > 3 * dc:
                sus.append(f"distance_m {d:g} m is more than 3x the commanded {dc:g} m (measured in cm or feet?)")
        if out.get("positive_work_j") is not None and d is not None and d > 0 and out["positive_work_j"] / d > 20000:
            sus.append(f"positive_work_j {out['positive_work_j']:g} J over {d:g} m is implausibly high")
    elif test == "push":
        md = out.get("measured_duration_ms")
        planned = _f(row, "duration_ms")
        if md is not None and planned > 0 and md < 10:
            sus.append(f"measured_duration_ms {md:g} looks like seconds")
    return out, sus


def screen_outcome(row: Mapping, values: Mapping[str, Any]) -> tuple[dict, list[str]]:
    """Parse text ``values`` for the trial ``row`` and check them: (outcome, suspicions).

    The one screening every entry path applies (``record``, the interactive walk, the
    import, the form). Unparsable or impossible values raise ``ValueError``.
    """
    return check_plausible(row, parse_outcome(row["test"], values))
