"""Impulse tolerance of the conditions found by adaptive search (QUEST+), from the records.

A push protocol with a ``search:`` section, simulated, runs per controller x direction x
duration a sequence of pushes chosen by the search (:mod:`sawbench.sim.search_chain`). Each
is an ordinary record (its force is the applied ``measured_force_n``), so the logistic fit
of :mod:`sawbench.report.metrics.tolerance` works on them unchanged; but a handful of adaptively
placed pushes often separates successes from falls, which leaves the logistic fit without a
finite estimate. The search's own posterior is the estimate it was designed for: the report
replays the recorded history (force, success) in step order through
:meth:`sawbench.search.SearchDesign.replay` (the same computation the run made, so nothing
extra is stored) and gives its posterior J50, J90 and 95 % credible intervals in the
``impulse_tolerance`` row of that direction and duration, with ``method``
:data:`SEARCH_METHOD` and ``search_stopped`` (why the search ended: ``converged``,
``budget``, ``aborted`` (a slot was aborted or invalid), or null while it is unfinished).
A condition searched by several campaigns pooled into one report keeps its logistic row:
their histories are separate searches.

The replay needs the protocol's ``search:`` section, which the report takes from the
campaigns (:func:`search_protocols`, keyed by protocol hash as the records are). Rows pooled
over durations stay logistic fits.
"""
from __future__ import annotations

import math
from typing import Mapping

import pandas as pd

from sawbench.campaign.schedule import plans_search
from sawbench.report.metrics.frame import PENDING, RUN

#: ``method`` of an ``impulse_tolerance`` row found by adaptive search.
SEARCH_METHOD = ("adaptive search (QUEST+, Watson 2017): posterior median J50/J90 of a logistic boundary "
                 "with fixed lapse rate, 95% equal-tailed credible intervals, replayed from the records")
GROUP = ["controller", "source", "direction", "duration_ms"]


def search_protocols(campaigns: Mapping | None) -> dict[str, object]:
    """The push protocols with a ``search:`` section of ``campaigns`` (id -> Campaign), by hash."""
    out: dict[str, object] = {}
    for meta in (campaigns or {}).values():
        protocols = getattr(meta, "protocols", {}) or {}
        hashes = getattr(meta, "protocol_hashes", {}) or {}
        for name, p in protocols.items():
            if plans_search(p, simulation=True) and name in hashes:
                out[hashes[name]] = p
    return out


def learned_from(push: pd.DataFrame) -> pd.Series:
    """Which of the prepared push rows are search slots the design learned from: run (done),
    with a ``fell`` value and the force applied (as :func:`sawbench.sim.search_chain.search_history`
    takes them from the records)."""
    return push["search_step"].notna() & (push["status"] == RUN) & push["fell"].notna() & push["force_n"].notna()


def search_histories(push: pd.DataFrame) -> dict[tuple, dict]:
    """Per (controller, source, direction, duration_ms): the run search slots' history.

    ``push``: prepared push rows (:func:`sawbench.report.metrics.frame.prepare`). Returns
    ``{key: {"history": [(force_n, success), ...], "hashes": [...], "slots": n, "pending": n,
    "uninformative": n, "searches": n}}``, the history in step order; ``slots`` counts every
    planned slot, ``pending`` those without a record, ``uninformative`` the aborted or invalid
    ones, ``searches`` the campaigns that searched the condition (reports pooled over
    campaigns may hold several; their histories are separate searches and are not replayed
    as one).
    """
    slots = push[push["search_step"].notna()]
    if slots.empty:
        return {}
    out = {}
    for key, g in slots.groupby(GROUP, sort=True, dropna=False):
        g = g.sort_values(["campaign_id", "search_step"], kind="stable")
        run = g[learned_from(g)]
        out[key] = {"history": [(float(f), not bool(fell)) for f, fell in zip(run["force_n"], run["fell"])],
                    "hashes": list(dict.fromkeys(g["protocol_hash"].dropna().astype(str))),
                    "slots": len(g), "pending": int((g["status"] == PENDING).sum()),
                    "uninformative": int(g["status"].isin(("aborted", "invalid")).sum()),
                    "searches": int(g["campaign_id"].nunique())}
    return out


def search_estimate(protocol, duration_ms: float, history: list[tuple[float, bool]]):
    """The search's estimate after ``history`` (a :class:`sawbench.search.SearchEstimate`): the
    design the run used (:meth:`sawbench.search.SearchDesign.for_protocol`), replayed."""
    from sawbench.search import SearchDesign
    return SearchDesign.for_protocol(protocol, duration_ms, history, choose=False).estimate()


def search_row(estimate, slots: int, pending: int = 0, uninformative: int = 0) -> dict:
    """The ``impulse_tolerance`` fields a search's estimate sets (see :data:`SEARCH_METHOD`).

    A search with every slot recorded is over even if its design did not stop: it ``aborted``
    when a slot was aborted or invalid (the run ends a search there), else its ``budget`` ran out.
    """
    notes = [f"{estimate.trials} of {slots} search slots run"]
    stopped = estimate.stopped
    if stopped is None and pending == 0:
        stopped = "aborted" if uninformative else "budget"
    if uninformative:
        notes.append(f"{uninformative} slot(s) aborted or invalid")
    if estimate.at_range_end:
        notes.append(f"the J50 interval reaches the {estimate.at_range_end} end of the search range "
                     f"({estimate.force_range_n[0]:g} to {estimate.force_range_n[1]:g} N): the boundary may lie "
                     "beyond it")
    return dict(impulse_ns_50=estimate.j50_ns, ci_low=estimate.ci_low_ns, ci_high=estimate.ci_high_ns,
                impulse_ns_90=estimate.j90_ns, ci90_low=estimate.ci90_low_ns, ci90_high=estimate.ci90_high_ns,
                status="ok", intercept=math.nan, slope_per_ns=math.nan, extrapolated_50=False,
                extrapolated_90=False, bracket_low_ns=math.nan, bracket_high_ns=math.nan,
                method=SEARCH_METHOD, search_stopped=stopped, note="; ".join(notes))


def apply_search_estimates(table: pd.DataFrame, push: pd.DataFrame, protocols: Mapping[str, object]) -> pd.DataFrame:
    """``table`` (impulse tolerance rows) with the per-duration rows of searched conditions
    replaced by the search's posterior (see the module docstring). A condition whose
    protocol is not in ``protocols`` (or whose search has no run trial) keeps its logistic row."""
    histories = search_histories(push)
    if not histories or table.empty:
        return table
    table = table.copy()
    for key, h in histories.items():
        protocol = next((protocols[k] for k in h["hashes"] if k in protocols), None)
        if protocol is None or not h["history"] or h["searches"] > 1 or len(h["hashes"]) > 1:
            continue  # several searches pooled: their records keep the logistic fit of the row
        c, src, d, dur = key
        sel = ((table["controller"] == c) & (table["source"] == src) & (table["direction"] == d)
               & (table["duration_ms"] == dur))
        if not sel.any():
            continue
        try:
            estimate = search_estimate(protocol, dur, h["history"])
        except ValueError:  # a recorded force outside the protocol's search range: keep the logistic row
            continue
        fields = search_row(estimate, h["slots"], h["pending"], h["uninformative"])
        for col, v in fields.items():
            if isinstance(v, str) or v is None:
                table[col] = table[col].astype(object)
            table.loc[sel, col] = v
    return table
