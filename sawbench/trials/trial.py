"""A planned trial: one row of ``schedule.csv``, typed once.

The schedule is parsed into :class:`Trial` objects when a campaign is loaded, and every
consumer (sheets, entry paths, forms, report, simulation) reads their typed attributes;
nobody re-parses the CSV text. Quantities derived from the settings (the impulse F·Δt,
the commanded rotation and distance) are computed here and nowhere else.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from enum import Enum
from typing import Any, Mapping

import numpy as np


class TestName(str, Enum):
    """The paper's four tests. Members are strings ("push" == TestName.PUSH), so they compare
    equal to the names stored in schedules, records and DataFrames."""

    PUSH = "push"
    ROTATION = "rotation"
    VELOCITY = "velocity"
    ENERGY = "energy"

    def __str__(self) -> str:
        return self.value


TESTS = tuple(t.value for t in TestName)
#: The tests whose trials are walks (a velocity walk may also measure energy).
WALK_TESTS = (TestName.VELOCITY, TestName.ENERGY)

#: Columns of schedule.csv, in order. Parameters not used by a test are left empty.
SCHEDULE_COLUMNS = [
    "order", "trial_id", "test", "protocol", "controller", "repeat", "condition_id",
    "direction", "force_n", "mass_kg", "duration_ms", "impulse_ns",
    "omega_rad_s", "duration_s", "commanded_rotation_deg",
    "velocity_x_m_s", "velocity_y_m_s", "commanded_distance_m", "measures_energy",
    "stop_rule", "search_step",
]
#: schedule.csv columns a folder planned by an older sawbench may lack (read as empty).
OPTIONAL_COLUMNS = ("search_step",)
#: schedule.csv columns computed from the others (written for people and other tools, never read back).
DERIVED_COLUMNS = ("impulse_ns", "commanded_rotation_deg", "commanded_distance_m")


def id_parts(trial_id: str) -> list[str]:
    """A trial id cut where it may wrap: after each '-' that ends a part (never inside ``-y``, ``79N``,
    ``117.68N`` or ``sc_pp``). ``push-a--y-79N-200ms-r1`` -> ``push-``, ``a-``, ``-y-``, ``79N-``, ``200ms-``, ``r1``."""
    parts, start = [], 0
    for i, ch in enumerate(trial_id):
        if ch == "-" and i > 0 and trial_id[i - 1] != "-":
            parts.append(trial_id[start:i + 1])
            start = i + 1
    return parts + ([trial_id[start:]] if start < len(trial_id) else [])


def _same_kind(value):
    """A Python float for scalar input, the array (or Series) otherwise."""
    return float(value) if np.ndim(value) == 0 else value


def impulse_ns(force_n, duration_ms):
    """The impulse J = F·Δt in N·s of a push of ``force_n`` newtons for ``duration_ms`` milliseconds.

    Rounded to 0.1 mN·s, as written in schedule.csv. Scalars or arrays (the report's columns):
    one computation for every consumer.
    """
    return _same_kind(np.round(np.multiply(force_n, duration_ms) / 1000.0, 4))


def commanded_rotation_deg(omega_rad_s, duration_s):
    """θc = ω·Δt in degrees (scalars or arrays)."""
    return _same_kind(np.round(np.degrees(np.multiply(omega_rad_s, duration_s)), 9))


def commanded_distance_m(velocity_x_m_s, velocity_y_m_s, duration_s):
    """d_c = |v|·Δt in metres (scalars or arrays; a missing component counts as 0)."""
    speed = np.hypot(np.nan_to_num(velocity_x_m_s), np.nan_to_num(velocity_y_m_s))
    return _same_kind(np.round(speed * duration_s, 4))


@dataclass(frozen=True, slots=True)
class Trial:
    """One planned trial. Settings that do not apply to the test are None."""

    order: int
    trial_id: str
    test: str
    protocol: str
    controller: str
    repeat: int
    condition_id: str
    stop_rule: str = "none"
    direction: str | None = None
    force_n: float | None = None
    mass_kg: float | None = None
    duration_ms: float | None = None
    omega_rad_s: float | None = None
    duration_s: float | None = None
    velocity_x_m_s: float | None = None
    velocity_y_m_s: float | None = None
    measures_energy: bool = False
    #: The step (1, 2, ...) of an adaptive push search slot (``stop_rule`` ``search``): its force
    #: is chosen when the trial runs, so ``force_n`` is None in the schedule. None for every other trial.
    search_step: int | None = None

    # -- derived quantities (the one place each is computed) -----------------------------
    @property
    def impulse_ns(self) -> float | None:
        """J = F·Δt (N·s) of a push trial; None for other tests."""
        if self.force_n is None or self.duration_ms is None:
            return None
        return impulse_ns(self.force_n, self.duration_ms)

    @property
    def is_search_slot(self) -> bool:
        """A slot of an adaptive push search (the force is chosen when it runs)."""
        return self.search_step is not None

    @property
    def commanded_rotation_deg(self) -> float | None:
        """θc = ω·Δt in degrees of a rotation trial; None for other tests."""
        if self.omega_rad_s is None or self.duration_s is None:
            return None
        return commanded_rotation_deg(self.omega_rad_s, self.duration_s)

    @property
    def speed_m_s(self) -> float | None:
        """Commanded walking speed |v| of a walk trial; None for other tests."""
        if self.velocity_x_m_s is None and self.velocity_y_m_s is None:
            return None
        return math.hypot(self.velocity_x_m_s or 0.0, self.velocity_y_m_s or 0.0)

    @property
    def commanded_distance_m(self) -> float | None:
        """d_c = |v|·Δt of a walk trial; None for other tests."""
        if self.speed_m_s is None or self.duration_s is None:
            return None
        return commanded_distance_m(self.velocity_x_m_s or 0.0, self.velocity_y_m_s or 0.0, self.duration_s)

    @property
    def is_walk(self) -> bool:
        """A velocity or energy trial (both are walks)."""
        return self.test in WALK_TESTS

    @property
    def takes_energy(self) -> bool:
        """True when the trial's walk measures energy (an energy trial, or a shared velocity walk)."""
        return self.test == TestName.ENERGY or (self.test == TestName.VELOCITY and self.measures_energy)

    @classmethod
    def standalone(cls, test: str, settings: Mapping[str, Any] | None = None, **more: Any) -> "Trial":
        """A trial outside any campaign, from its settings alone (to run one simulation procedure).

        ``Trial.standalone("push", direction="+x", force_n=100, duration_ms=200)``. Settings
        are parsed as schedule.csv cells are, so text, numbers and bools all work.
        """
        cells = {k: ("true" if v is True else "false" if v is False else v)
                 for k, v in {**(settings or {}), **more}.items()}
        return cls.from_row({"order": 1, "trial_id": f"{test}-standalone", "test": test, "protocol": test,
                             "controller": "standalone", "repeat": 1, "condition_id": "standalone", **cells},
                            "trial settings")

    # -- schedule.csv --------------------------------------------------------------------
    def row(self) -> dict[str, Any]:
        """The trial as a schedule.csv row (text cells; empty where a setting does not apply)."""
        values = {**asdict(self), **{c: getattr(self, c) for c in DERIVED_COLUMNS}}
        return {c: _cell(values[c]) for c in SCHEDULE_COLUMNS}

    @classmethod
    def from_row(cls, row: Mapping[str, Any], where: str = "schedule.csv") -> "Trial":
        """Parse a schedule.csv row (text cells); raises ``ValueError`` naming ``where`` and the column."""
        kwargs: dict[str, Any] = {}
        for f in fields(cls):
            raw = row.get(f.name, "")
            text = "" if raw is None else str(raw).strip()
            try:
                kwargs[f.name] = _parse(f.name, text)
            except ValueError as exc:
                raise ValueError(f"{where}: column {f.name}: {exc}") from None
        if kwargs["test"] not in TESTS:
            raise ValueError(f"{where}: column test: expected one of {', '.join(TESTS)}, got {kwargs['test']!r}")
        for name in ("order", "trial_id", "protocol", "controller", "repeat", "condition_id"):
            if kwargs[name] in (None, ""):
                raise ValueError(f"{where}: column {name}: empty")
        return cls(**kwargs)


def column_kinds() -> dict[str, str]:
    """The kind of each schedule.csv column a :class:`Trial` is read from: int, float, bool or text."""
    kinds = {}
    for f in fields(Trial):
        kinds[f.name] = ("int" if f.name in _INTS else "optional_int" if f.name in _OPTIONAL_INTS
                         else "float" if f.name in _FLOATS else "bool" if f.name == "measures_energy" else "text")
    return kinds


def trials_from_columns(columns: Mapping[str, list]) -> list[Trial]:
    """Trials from already typed columns (lists of Python values, None where empty)."""
    names = [f.name for f in fields(Trial)]
    return [Trial(*values) for values in zip(*(columns[n] for n in names))]


_INTS = {"order", "repeat"}
_OPTIONAL_INTS = {"search_step"}
_FLOATS = {"force_n", "mass_kg", "duration_ms", "omega_rad_s", "duration_s", "velocity_x_m_s", "velocity_y_m_s"}
_OPTIONAL_TEXT = {"direction"}


def _parse(name: str, text: str) -> Any:
    if name in _INTS:
        try:
            return int(text)
        except ValueError:
            raise ValueError(f"expected a whole number, got {text!r}") from None
    if name in _OPTIONAL_INTS:
        if text == "":
            return None
        try:
            v = int(text)
        except ValueError:
            raise ValueError(f"expected a whole number or empty, got {text!r}") from None
        if v < 1:
            raise ValueError(f"expected a step of 1 or more, got {text!r}")
        return v
    if name in _FLOATS:
        if text == "":
            return None
        try:
            v = float(text)
        except ValueError:
            raise ValueError(f"expected a number, got {text!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"expected a finite number, got {text!r}")
        return v
    if name == "measures_energy":
        if text in ("", "false"):
            return False
        if text == "true":
            return True
        raise ValueError(f"expected true or false, got {text!r}")
    if name in _OPTIONAL_TEXT:
        return text or None
    if name == "stop_rule":
        return text or "none"
    return text


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return str(v)
