"""One adaptive push search while a campaign is simulated: its design and its slots.

A push protocol with a ``search:`` section, planned for simulation, has per controller x
direction x duration ``budget`` slots (``stop_rule`` ``search``, force empty; see
:mod:`sawbench.campaign.schedule`). They form one chain (:func:`sawbench.sim.chains.chain_key`)
and :class:`SearchChain` runs it:

- when a slot is submitted, the design (:class:`sawbench.search.SearchDesign`) chooses its
  force and the slot runs as a copy of the planned trial with that force
  (``dataclasses.replace``); the record then carries the force applied
  (``measured_force_n``) and ``sim.search = {step, force_n, method}``;
- after each stored result the design is updated with it (success = done and did not fall);
  an aborted or invalid trial tells the design nothing, so it would choose the same force
  again: it ends the search (``aborted``);
- once the design stops (``converged``: the J50 interval is narrow enough; ``budget``), the
  slots left are recorded ``not_run`` with a note saying why, through the same records API;
- a resumed run rebuilds the design with :meth:`SearchDesign.replay` from the recorded slots
  in step order (force from the record), so it continues exactly as the interrupted run would.

Nothing but the records is stored: the report replays the same history to give the
search's posterior (:mod:`sawbench.report.metrics.search_tolerance`).
"""
from __future__ import annotations

import dataclasses
from typing import Any, Iterable, Mapping

from ..trials.trial import Trial

#: Record statuses a search learns nothing from (the slot is used up all the same).
_UNINFORMATIVE = ("aborted", "invalid")


def is_search_chain(chain: list[Trial]) -> bool:
    """True when the chain is the slots of one adaptive push search."""
    return bool(chain) and chain[0].is_search_slot


def search_history(slots: Iterable[Trial], records: Mapping[str, Any]) -> list[tuple[float, bool]]:
    """(force, success) of the run slots in step order, from their records (``records``: trial id ->
    current record). Slots without a done record with a force and an outcome are left out."""
    out = []
    for t in sorted(slots, key=lambda t: t.search_step or 0):
        rec = records.get(t.trial_id)
        if rec is None or rec.status != "done" or getattr(rec, "fell", None) is None:
            continue
        force = getattr(rec, "measured_force_n", None)  # the force applied, as the report reads it
        if force is not None:
            out.append((float(force), not rec.fell))
    return out


def stop_note(stopped: str | None, used: int, budget: int) -> str:
    """The note of a slot the search leaves unrun."""
    why = {"converged": "the J50 interval is narrower than the protocol's stop_width_ns",
           "budget": "the trial budget is spent",
           "aborted": "a slot was aborted or invalid, and the design would push again at the same force"}.get(str(stopped), str(stopped))
    return f"search stopped after {used} of {budget} slots ({stopped}: {why}); not needed"


class SearchChain:
    """The slots of one search (one controller x direction x duration) and its design.

    ``slots``: the chain's planned trials (all of them, recorded or not); ``records``: the
    current records of the campaign (trial id -> record), which rebuild the design.
    """

    def __init__(self, protocol, slots: list[Trial], records: Mapping[str, Any]):
        self.slots = sorted(slots, key=lambda t: t.search_step or 0)
        self.protocol = protocol
        self.method = str(protocol.search.method)
        self.duration_ms = float(self.slots[0].duration_ms)
        from ..search import SearchDesign
        self.design = SearchDesign.for_protocol(protocol, self.duration_ms, search_history(self.slots, records))
        self.waiting = [t for t in self.slots if t.trial_id not in records]
        self.used = len(self.slots) - len(self.waiting)
        # an aborted or invalid slot ends the search: the design would push again at the same force
        self._halted = "aborted" if any(
            getattr(records.get(t.trial_id), "status", None) in _UNINFORMATIVE for t in self.slots) else None

    @property
    def stopped(self) -> str | None:
        """Why the search stopped (``converged``, ``budget``, ``aborted``), or None while it goes on."""
        return self._halted or self.design.stopped

    def next_trial(self, pending: set[str]) -> Trial | None:
        """The next slot to run, with the force the design chooses; None when the search is over.

        ``pending``: ids still to run (a slot no longer in it is passed over).
        """
        while self.waiting and self.waiting[0].trial_id not in pending:
            self.waiting.pop(0)
        if not self.waiting or self.stopped:
            return None
        force = self.design.next_force()
        if force is None:
            return None
        slot = self.waiting.pop(0)
        self.used += 1
        return dataclasses.replace(slot, force_n=round(float(force), 4))

    def search_info(self, trial: Trial) -> dict:
        """The record's ``sim.search`` section of a slot run with ``trial.force_n``."""
        return {"step": int(trial.search_step), "force_n": float(trial.force_n), "method": self.method}

    def learn(self, trial: Trial, record: Any) -> None:
        """Update the design with the stored record of ``trial`` (nothing for an aborted or invalid one)."""
        if record.status in _UNINFORMATIVE:
            self._halted = "aborted"
            return
        if getattr(record, "fell", None) is None:
            return
        self.design.update(float(trial.force_n), not record.fell)

    def leftover(self, pending: set[str]) -> list[Trial]:
        """The slots left unrun once the design stopped (empty while it goes on)."""
        if not self.stopped:
            return []
        left = [t for t in self.waiting if t.trial_id in pending]
        self.waiting = []
        return left

    def leftover_note(self) -> str:
        """The note the leftover slots are recorded ``not_run`` with."""
        return stop_note(self.stopped, self.used, len(self.slots))
