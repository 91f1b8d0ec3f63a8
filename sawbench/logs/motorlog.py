"""The in-memory motor log every reader produces, and the checks run on it.

Channels have canonical names whatever the file's layout: ``time_s``,
``<motor>.torque_nm``, ``<motor>.velocity_rad_s``, ``<motor>.power_w`` and ``command``.
Messages about a channel also name the file's own column and the row (or line) so the
user can find the bad value.
"""
from __future__ import annotations

import difflib
import fnmatch
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ValidationError

WALK, STAND = "walk", "stand"


def close_matches(name: str, available: list[str], n: int = 3) -> str:
    """`` (close: a, b)`` for a message, or an empty string."""
    near = difflib.get_close_matches(name, available, n=n, cutoff=0.6)
    return f" (close: {', '.join(near)})" if near else ""


def _default_locate(row: int) -> str:
    return f"row {row}"


@dataclass
class MotorLog:
    """Time series of per-motor torque and velocity (or power) in SI units.

    ``torque_nm`` and ``velocity_rad_s`` are (n, m) arrays in ``motor_names`` order, or
    None for a log that only has per-motor ``power_w``. ``command`` holds ``"walk"`` or
    ``"stand"`` per sample (a zero-order hold: a value holds until the next sample).
    """

    time_s: np.ndarray
    torque_nm: np.ndarray | None
    velocity_rad_s: np.ndarray | None
    motor_names: list[str]
    command: np.ndarray | None = None
    power_w: np.ndarray | None = None
    source: str = "<memory>"
    files: list[Path] = field(default_factory=list)
    columns: dict[str, str] = field(default_factory=dict)
    locate: Callable[[int], str] = _default_locate

    def __post_init__(self) -> None:
        check_time_increasing(self.time_s, self.source, self.columns.get("time_s", "time_s"), self.locate)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.time_s.size)

    def channels(self) -> list[str]:
        """The canonical names of the channels this log holds."""
        names = ["time_s"]
        for kind, arr in (("torque_nm", self.torque_nm), ("velocity_rad_s", self.velocity_rad_s),
                          ("power_w", self.power_w)):
            if arr is not None:
                names += [f"{m}.{kind}" for m in self.motor_names]
        if self.command is not None:
            names.append("command")
        return names

    def column_of(self, channel: str) -> str:
        """The file's column behind a canonical channel name (for messages)."""
        return self.columns.get(channel, channel)

    def power(self) -> np.ndarray:
        """Per-motor power τ·ω in W, (n, m); a logged power channel only when there is no torque."""
        if self.torque_nm is not None and self.velocity_rad_s is not None:
            return self.torque_nm * self.velocity_rad_s
        if self.power_w is not None:
            return self.power_w
        raise ValidationError(f"{self.source}: has neither torque and velocity nor power channels")

    def require_channels(self, required: list[str]) -> None:
        """Fail unless every entry (a canonical channel name or glob) matches a channel."""
        have = self.channels()
        missing = [pat for pat in required if not fnmatch.filter(have, pat)]
        if missing:
            problems = [f"{pat}: not in the log{close_matches(pat, have)}" for pat in missing]
            shown = ", ".join(have[:8]) + (", ..." if len(have) > 8 else "")
            raise ValidationError(
                f"{self.source}: missing required channel(s): {', '.join(missing)}; "
                f"the log has {len(have)} channel(s): {shown}", problems)

    def select_motors(self, motors: list[str]) -> MotorLog:
        """A copy restricted to ``motors`` (in that order); unknown names are an error."""
        unknown = [m for m in motors if m not in self.motor_names]
        if unknown:
            raise ValidationError(
                f"{self.source}: unknown motor(s) {', '.join(unknown)}; the log has: {', '.join(self.motor_names)}",
                [f"{m}: not in the log{close_matches(m, self.motor_names)}" for m in unknown])
        idx = [self.motor_names.index(m) for m in motors]
        pick = (lambda a: None if a is None else a[:, idx])
        return replace(self, torque_nm=pick(self.torque_nm), velocity_rad_s=pick(self.velocity_rad_s),
                       power_w=pick(self.power_w), motor_names=list(motors))

    def walking_window(self) -> tuple[float, float]:
        """(start, end) in s of the walk, from the command channel.

        The window runs from the first ``walk`` sample to the first ``stand`` sample after
        it (the command holds until the next sample), or to the log's end. Fails when there
        is no command channel, no walk, or more than one separate walk.
        """
        hint = "give the walking window explicitly (--window START:END in seconds)"
        if self.command is None:
            raise ValidationError(f"{self.source}: the log has no command channel to find the walk in; {hint}")
        walking = np.asarray(self.command) == WALK
        if not walking.any():
            raise ValidationError(f"{self.source}: the command channel never says {WALK!r}; {hint}")
        edges = np.diff(walking.astype(np.int8))
        starts = np.flatnonzero(edges == 1) + 1
        ends = np.flatnonzero(edges == -1) + 1
        if walking[0]:
            starts = np.concatenate(([0], starts))
        if walking[-1]:
            ends = np.concatenate((ends, [self.n_samples - 1]))
        t = self.time_s
        if starts.size > 1:
            spans = [f"[{t[a]:g}, {t[b]:g}] s" for a, b in zip(starts[:5], ends[:5])]
            raise ValidationError(
                f"{self.source}: ambiguous walking window: the command channel has {starts.size} separate walks "
                f"({', '.join(spans)}{', ...' if starts.size > 5 else ''}); {hint}")
        start, end = float(t[starts[0]]), float(t[ends[0]])
        if not end > start:
            raise ValidationError(f"{self.source}: the walk in the command channel is a single sample "
                                  f"at {start:g} s (the log's last); {hint}")
        return start, end

    def check_finite(self, rows: slice) -> None:
        """Fail on the first NaN/inf of a used channel in ``rows``, naming column, row and time."""
        problems = []
        for kind, arr in (("torque_nm", self.torque_nm), ("velocity_rad_s", self.velocity_rad_s),
                          ("power_w", None if self.torque_nm is not None else self.power_w)):
            if arr is None:
                continue
            bad = ~np.isfinite(arr[rows])
            if not bad.any():
                continue
            for j in np.flatnonzero(bad.any(axis=0)):
                row = int(np.flatnonzero(bad[:, j])[0]) + (rows.start or 0)
                col = self.column_of(f"{self.motor_names[j]}.{kind}")
                problems.append(f"column {col!r}: {float(arr[row, j])!r} at {self.locate(row)} (t = {self.time_s[row]:g} s)")
        if problems:
            raise ValidationError(f"{self.source}: missing or non-finite values in {len(problems)} used column(s)",
                                  problems)

    def check_gaps(self, rows: slice, max_gap_factor: float | None) -> None:
        """Fail when a time step in ``rows`` exceeds ``max_gap_factor`` × the median step."""
        lo = rows.start or 0
        hi = self.n_samples if rows.stop is None else rows.stop
        median, big = find_gaps(self.time_s, lo, hi, max_gap_factor)
        if big.size:
            steps = np.diff(self.time_s)
            shown = [f"{steps[i]:g} s between {self.locate(i)} (t = {self.time_s[i]:g} s) and "
                     f"t = {self.time_s[i + 1]:g} s" for i in big[:5]]
            raise ValidationError(
                f"{self.source}: {big.size} gap(s) longer than {max_gap_factor:g} × the median step "
                f"({median:g} s) inside the window; the log lost samples there (raise the gap threshold "
                "to accept them)", shown)


def find_gaps(time_s: np.ndarray, lo: int, hi: int, max_gap_factor: float | None) -> tuple[float, np.ndarray]:
    """(median step of the whole series, indices i in [lo, hi - 1) whose step t[i+1] - t[i] is a gap).

    A gap is a step longer than ``max_gap_factor`` × the median step; None finds none.
    Motor logs and pose streams use the same rule.
    """
    t = np.asarray(time_s, dtype=float)
    if max_gap_factor is None or t.size < 3:
        return 0.0, np.array([], dtype=int)
    steps = np.diff(t)
    median = float(np.median(steps))
    local = steps[lo:max(hi - 1, lo)]
    return median, np.flatnonzero(local > max_gap_factor * median) + lo


def check_time_increasing(time_s: np.ndarray, source: str, column: str,
                          locate: Callable[[int], str] = _default_locate) -> None:
    """Fail unless ``time_s`` is finite and strictly increasing, listing the offending rows."""
    t = np.asarray(time_s)
    if t.ndim != 1 or t.size < 2:
        raise ValidationError(f"{source}: needs at least 2 samples, found {t.size}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ValidationError(f"{source}: column {column!r}: missing or non-finite time at "
                              + ", ".join(locate(int(r)) for r in bad[:5]) + (", ..." if bad.size > 5 else ""))
    back = np.flatnonzero(np.diff(t) <= 0) + 1
    if back.size:
        shown = [f"{locate(int(r))}: {t[r]:g} s after {t[r - 1]:g} s" for r in back[:5]]
        raise ValidationError(
            f"{source}: column {column!r}: time is not strictly increasing at {back.size} row(s)"
            + (" (showing the first 5)" if back.size > 5 else ""), shown)
