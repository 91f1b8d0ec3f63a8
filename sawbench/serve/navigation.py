"""Which trial comes next, the trial list's filters and pages, and the controller switch.

- The *run queue* is what is left to run, in run order: every trial without a record (or
  offered again: a ``pending`` record, once the fall that skipped it was corrected), and
  every trial recorded as ``aborted`` whose protocol has ``rerun_aborted`` (the default),
  placed right after the last planned repeat of its condition. A push condition that
  already ended by a fall (its stop rule) offers no re-run.
- "Next trial" can be scoped to a test and a controller: the scope is remembered in a
  cookie, so every save leads to the next trial of the same scope.
- ``/trials`` filters by test, controller and status, searches by id, and pages.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping
from urllib.parse import parse_qsl, urlencode

from ..campaign import Campaign, trials_to_skip
from ..store import RecordState
from ..trials.trial import TestName, Trial

SCOPE_COOKIE = "sawbench_scope"
#: Rows per page of /trials.
PER_PAGE = 50
#: Statuses /trials filters by ("pending": no record yet).
LIST_STATUSES = ("pending", "done", "not_run", "aborted", "invalid")


@dataclass(frozen=True)
class Scope:
    """The part of the campaign "Next trial" walks through (empty: everything)."""

    test: str = ""
    controller: str = ""

    def matches(self, trial: Trial) -> bool:
        """Whether ``trial`` is in the scope."""
        return (not self.test or trial.test == self.test) and (not self.controller or trial.controller == self.controller)

    def cookie(self) -> str:
        """The scope as cookie text."""
        return urlencode({"test": self.test, "controller": self.controller})

    def label(self) -> str:
        """The scope in words ("" for the whole campaign)."""
        parts = [p for p in (self.test and f"{self.test} trials", self.controller and f"controller {self.controller}") if p]
        return ", ".join(parts)

    def __bool__(self) -> bool:
        return bool(self.test or self.controller)


def scope_of(campaign: Campaign, test: str | None, controller: str | None, cookie: str | None) -> Scope:
    """The scope asked for in the query (``test``, ``controller``; None: not given), else the cookie's.

    Values that are not a test or controller of the campaign are ignored.
    """
    saved = dict(parse_qsl(cookie or "", keep_blank_values=True)) if cookie else {}
    t = test if test is not None else saved.get("test", "")
    c = controller if controller is not None else saved.get("controller", "")
    tests = {r.test for r in campaign.schedule}
    return Scope(t if t in tests else "", c if c in campaign.controllers else "")


def _reruns(campaign: Campaign, states: Mapping[str, RecordState]) -> list[Trial]:
    """Aborted trials to offer again: protocol allows it, and their condition was not stopped by a fall."""
    aborted = [t for t in campaign.schedule if (s := states.get(t.trial_id)) is not None and s.status == "aborted"
               and getattr(campaign.protocol_of(t), "rerun_aborted", True)]
    if not aborted:
        return []
    fell = {tid: bool(s.fell) for tid, s in states.items() if s.test == TestName.PUSH and s.status == "done"}
    stopped = {(t.controller, t.condition_id) for t in campaign.schedule
               if t.test == TestName.PUSH and t.stop_rule != "none" and fell.get(t.trial_id)}
    ids = {t.trial_id for t in aborted}
    skip = trials_to_skip(campaign.schedule, fell, {tid for tid, s in states.items() if s.status != "pending"} - ids)
    return [t for t in aborted if (t.controller, t.condition_id) not in stopped and t.trial_id not in skip]


def run_queue(campaign: Campaign, states: Mapping[str, RecordState], scope: Scope = Scope()) -> list[Trial]:
    """The trials still to run in ``scope``, in run order (re-runs of aborted trials after their condition).

    ``states``: the current record of every recorded trial; a ``pending`` one is to run.
    """
    last_of_condition: dict[tuple, int] = {}
    for t in campaign.schedule:
        key = (t.protocol, t.controller, t.condition_id)
        last_of_condition[key] = max(last_of_condition.get(key, 0), t.order)
    keyed = [((t.order, 0, t.order), t) for t in campaign.schedule
             if t.trial_id not in states or states[t.trial_id].status == "pending"]
    keyed += [((last_of_condition[(t.protocol, t.controller, t.condition_id)], 1, t.order), t)
              for t in _reruns(campaign, states)]
    return [t for _, t in sorted(keyed, key=lambda kv: kv[0]) if scope.matches(t)]


def previous_in_run_order(campaign: Campaign, trial: Trial) -> Trial | None:
    """The trial planned just before ``trial`` (None for the first)."""
    before = [t for t in campaign.schedule if t.order < trial.order]
    return max(before, key=lambda t: t.order) if before else None


def scope_choices(campaign: Campaign) -> dict[str, list[str]]:
    """The tests and controllers a scope can be set to, in plan order."""
    return {"tests": list(dict.fromkeys(t.test for t in sorted(campaign.schedule, key=lambda t: t.order))),
            "controllers": list(campaign.controllers)}


@dataclass
class TrialPage:
    """One page of the filtered trial list."""

    rows: list[dict]
    matched: int
    page: int
    pages: int

    def query(self, filters: Mapping[str, str], page: int) -> str:
        """The query string of another page with the same filters."""
        return urlencode({**{k: v for k, v in filters.items() if v}, "page": page})


def filter_trials(rows: Iterable[dict], *, test: str = "", controller: str = "", status: str = "", q: str = "",
                  page: int = 1, per_page: int = PER_PAGE) -> TrialPage:
    """The rows matching every given filter (``q``: part of the trial id, any case), one page of them.

    ``page`` is clamped to the pages there are (1 when nothing matches).
    """
    needle = q.strip().lower()
    hits = [r for r in rows if (not test or r["test"] == test) and (not controller or r["controller"] == controller)
            and (not status or r["status"] == status) and (not needle or needle in r["trial_id"].lower())]
    pages = max(1, math.ceil(len(hits) / per_page))
    page = min(max(1, page), pages)
    return TrialPage(hits[(page - 1) * per_page: page * per_page], len(hits), page, pages)
