"""The caveats of a push comparison, said once for both sides.

The push comparison model (:mod:`sawbench.report.verdict.pushmodel`) notes per side why an
interval or an estimate needs care ("base: J50 interval unbounded (Fieller: slope not
clearly below zero)", "base: J90 interval unbounded (...)", and the same for the other
side). :func:`join_side_notes` turns the notes of both sides into the verdict row's
``reason``: every unbounded Fieller interval of the pair in one phrase ("J50 and J90
Fieller intervals unbounded for base and quick (slope not clearly below zero)"), in the
place of the first such note; a note both sides share said once for both ("J90 interval
lower bound clipped to 0 N·s" of both: "a and b: J90 interval lower bound clipped to 0 N·s");
every other note kept, in its order, once.
"""
from __future__ import annotations

import re

#: A per-side note of an unbounded Fieller interval, as the push comparison model writes it.
_UNBOUNDED = re.compile(r"^(?P<side>.+?): (?P<label>J\d+) interval unbounded \(Fieller: (?P<why>[^()]*)\)$")


def words_and(items) -> str:
    """``["a"]`` -> "a", ``["a", "b"]`` -> "a and b", ``["a", "b", "c"]`` -> "a, b and c"."""
    items = [str(i) for i in items]
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def split_notes(text: str | None) -> list[str]:
    """The notes of a ";"-joined text, stripped, empty ones left out; a ";" inside parentheses
    ("(Fieller: slope; not below zero)") belongs to its note."""
    parts, depth, current = [], 0, ""
    for ch in str(text or ""):
        depth += (ch == "(") - (ch == ")")
        if ch == ";" and depth == 0:
            parts.append(current.strip())
            current = ""
        else:
            current += ch
    parts.append(current.strip())
    return [p for p in parts if p]


def _side_message(part: str, sides) -> tuple[str | None, str]:
    """("a", "J50 extrapolated ...") for "a: J50 extrapolated ..." when "a" is one of ``sides``."""
    for side in sides:
        if side and part.startswith(f"{side}: "):
            return side, part[len(side) + 2:]
    return None, part


def join_side_notes(*texts: str | None, sides=()) -> str | None:
    """One reason from the per-side notes of a push comparison (see the module docstring).

    ``texts`` are "; "-joined notes, e.g. ``reason_a`` and ``reason_b`` of
    :func:`sawbench.report.verdict.pushmodel.compare_pair`. Sides whose unbounded intervals are the
    same share one phrase; sides with different ones get a phrase each, e.g. "J50 Fieller
    interval unbounded for hardware (...); J50 and J90 Fieller intervals unbounded for sim
    (...)". With ``sides`` (the side names the notes start with, "a: ...") a note that
    several sides share is said once, naming them. Returns None when there is no note.
    """
    out: list[str | None] = []
    slot: dict[str, int] = {}  # why -> index of its placeholder in out
    unbounded: dict[str, dict[str, list[str]]] = {}  # why -> side -> labels
    shared: dict[str, tuple[int, list[str]]] = {}  # message -> (index in out, sides)
    for text in texts:
        for part in split_notes(text):
            m = _UNBOUNDED.match(part)
            if m is None:
                side, message = _side_message(part, sides)
                if side is None:
                    if part not in out:
                        out.append(part)
                elif message not in shared:
                    shared[message] = (len(out), [side])
                    out.append(part)
                elif side not in shared[message][1]:
                    shared[message][1].append(side)
                continue
            if m["why"] not in slot:
                slot[m["why"]] = len(out)
                out.append(None)
            labels = unbounded.setdefault(m["why"], {}).setdefault(m["side"], [])
            if m["label"] not in labels:
                labels.append(m["label"])
    for message, (index, names) in shared.items():
        if len(names) > 1:
            out[index] = f"{words_and(names)}: {message}"
    for why, per_side in unbounded.items():
        by_labels: dict[tuple[str, ...], list[str]] = {}
        for side, labels in per_side.items():
            by_labels.setdefault(tuple(labels), []).append(side)
        out[slot[why]] = "; ".join(
            f"{words_and(labels)} Fieller interval{'s' if len(labels) > 1 else ''} unbounded for "
            f"{words_and(names)} ({why})" for labels, names in by_labels.items())
    return "; ".join(p for p in out if p) or None


__all__ = ["join_side_notes", "split_notes", "words_and"]
