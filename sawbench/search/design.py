"""The adaptive push search for one direction x duration: QUEST+ over a logistic boundary.

:class:`SearchDesign` holds the posterior over (F50, s) on a grid (see
:mod:`sawbench.search.psychometric`), asks QUEST+ (the ``questplus`` package, Watson 2017)
for the next force, the one that minimises the expected entropy of the posterior after
its outcome, and stops when the 95 % credible interval of J50 is narrower than
``stop_width_ns`` (after at least ``min_trials``) or when ``budget`` trials are spent.

Nothing inside is random and ties go to the lowest force, so the same history always
gives the same next force: a resumed run replays its recorded trials
(:meth:`SearchDesign.replay`) and continues exactly as the uninterrupted run would.
"""
from __future__ import annotations

import functools
import math
from typing import Optional, Sequence

import numpy as np

from ..errors import NotAvailable, ValidationError
from ..protocols.models import PushProtocol, PushSearch
from .estimate import SearchEstimate, range_end, target_estimate
from .psychometric import f50_grid, spread_grid, stimulus_grid, success_probability

#: ``method`` of every estimate (the report's rows name the method in a text of their own,
#: :data:`sawbench.report.metrics.search_tolerance.SEARCH_METHOD`).
METHOD = "adaptive search: QUEST+ (questplus), logistic with fixed lapse; 95% credible interval"
#: Outcome names in the QUEST+ outcome domain.
SUCCESS, FALL = "success", "fall"
#: Tolerance (N) within which a recorded force counts as the grid force it was chosen as.
_ON_GRID_N = 1e-6


@functools.cache
def _questplus_class() -> type:
    """QUEST+ with the push model's falling logistic as its psychometric function.

    ``questplus`` ships Weibull and normal-CDF functions; the likelihood table is the only
    thing that changes, so stimulus selection, updating and the entropy are the package's.
    It is imported here, when a search is first built: ``questplus`` is GPL-3.0 and comes
    with the optional extra ``sawbench[search]`` (in ``sawbench[all]``), so the rest of
    sawbench stays MIT and works without it.
    """
    try:
        import xarray as xr
        from questplus.qp import QuestPlus
    except ImportError as exc:
        raise NotAvailable("the adaptive push search (protocol section `search:`)", "search") from exc

    class LogisticQuestPlus(QuestPlus):
        def __init__(self, *, forces_n, f50_n, spread_n, lapse: float):
            self._lapse = lapse
            super().__init__(stim_domain={"force_n": forces_n},
                             param_domain={"f50_n": f50_n, "spread_n": spread_n},
                             outcome_domain={"outcome": [SUCCESS, FALL]},
                             func="norm_cdf", stim_scale="linear",  # nominal: _gen_likelihoods replaces it
                             stim_selection_method="min_entropy", param_estimation_method="mean")

        def _gen_likelihoods(self):
            forces = self.stim_domain["force_n"]
            f50 = self.param_domain["f50_n"]
            spread = self.param_domain["spread_n"]
            p = success_probability(forces[:, None, None], f50[None, :, None], spread[None, None, :], self._lapse)
            return xr.DataArray(np.stack([p, 1.0 - p]), dims=("outcome", "force_n", "f50_n", "spread_n"),
                                coords={"outcome": [SUCCESS, FALL], "force_n": forces, "f50_n": f50,
                                        "spread_n": spread})

    return LogisticQuestPlus


def search_force_range(protocol: PushProtocol, duration_ms: float) -> tuple[float, float]:
    """The forces a search at ``duration_ms`` may use: the protocol's force range, capped by
    its safety limit (F <= max_impulse_ns / duration). Raises ``ValidationError`` when the
    cap leaves no range.

    The ends have four decimals, as the forces a run pushes with (and the grid's planned
    forces) have: a force given as a mass (8.2 kg: 80.41453 N) is pushed at 80.4145 N, which
    must lie in the range. A cap is rounded down, never above the safety limit.
    """
    forces = [round(f.newtons, 4) for f in protocol.forces]
    lo, hi = min(forces), max(forces)
    cap = protocol.max_impulse_ns / (duration_ms / 1000.0)
    if cap < hi:
        hi = math.floor(cap * 1e4) / 1e4
    if hi <= lo:
        raise ValidationError(
            f"protocol {protocol.name}: at {duration_ms:g} ms the safety limit max_impulse_ns = "
            f"{protocol.max_impulse_ns:g} caps the force at {cap:.1f} N, not above the lowest force {lo:g} N: "
            "nothing to search")
    return (float(lo), float(hi))


def search_forces(protocol: PushProtocol, duration_ms: float) -> list[float]:
    """The forces (N) the search of ``protocol`` may choose from at ``duration_ms``."""
    if protocol.search is None:
        raise ValidationError(f"protocol {protocol.name} has no search section")
    rng = search_force_range(protocol, duration_ms)
    return [float(f) for f in stimulus_grid(rng, protocol.search.force_step_n)]


class SearchDesign:
    """Adaptive search of one direction x duration (see the module docstring).

    The posterior is kept here, updated by Bayes' rule with the same likelihood table and the
    same operations as ``questplus`` (its ``update``); QUEST+ itself is asked only for the next
    force. A design made with ``choose=False`` only estimates (what a report does with recorded
    outcomes) and needs no ``questplus``; with ``choose=True`` (the default) it needs it, and
    says which extra to install when it is missing.
    """

    def __init__(self, search: PushSearch, duration_ms: float, force_range_n: tuple[float, float], *,
                 choose: bool = True):
        lo, hi = (float(x) for x in force_range_n)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise ValueError(f"force range {force_range_n}: expected (low, high) with 0 < low < high")
        if not (math.isfinite(duration_ms) and duration_ms > 0):
            raise ValueError(f"duration {duration_ms} ms must be positive")
        if search.force_step_n >= hi - lo:
            raise ValueError(f"force_step_n {search.force_step_n:g} N is not smaller than the range {lo:g} to {hi:g} N")
        self.search = search
        self.duration_ms = float(duration_ms)
        self.force_range_n = (lo, hi)
        self.forces_n = stimulus_grid(self.force_range_n, search.force_step_n)
        self.f50_grid_n = f50_grid(self.force_range_n)
        self.spread_grid_n = spread_grid(self.force_range_n, search.force_step_n)
        self._qp_class = _questplus_class() if choose else None  # (raises NotAvailable without the extra)
        self._qp = None
        # the table questplus builds (LogisticQuestPlus._gen_likelihoods): [outcome, force, F50, spread]
        p = success_probability(self.forces_n[:, None, None], self.f50_grid_n[None, :, None],
                                self.spread_grid_n[None, None, :], search.lapse)
        self._likelihood = np.stack([p, 1.0 - p])
        prior = np.ones((self.f50_grid_n.size, self.spread_grid_n.size))  # uniform, as questplus's default
        self._posterior = prior / prior.sum()
        self._history: list[tuple[float, bool]] = []
        self._stopped: Optional[str] = None
        self._next: Optional[float] = None

    # -- running --------------------------------------------------------------------------

    @property
    def history(self) -> list[tuple[float, bool]]:
        """(force N, success) of every trial so far, in order."""
        return list(self._history)

    @property
    def stopped(self) -> Optional[str]:
        """``"converged"`` (J50 interval narrow enough), ``"budget"`` (trials spent) or None."""
        return self._stopped

    def next_force(self) -> Optional[float]:
        """The force (N) of the next push, or None once the search has stopped."""
        if self._stopped is not None:
            return None
        if self._qp_class is None:
            raise ValueError("this search design only estimates (made with choose=False): it chooses no force")
        if self._next is None:
            if self._qp is None:
                self._qp = self._qp_class(forces_n=self.forces_n, f50_n=self.f50_grid_n,
                                          spread_n=self.spread_grid_n, lapse=self.search.lapse)
            self._qp.posterior = self._qp.posterior.copy(data=self._posterior)
            self._next = float(self._qp.next_stim["force_n"])
        return self._next

    def update(self, force_n: float, success: bool) -> None:
        """Add the outcome of a push of ``force_n`` (stood: ``success`` True).

        The force must lie in the search range; a force off the grid (a recorded value
        rounded differently) is used as it is. Updates after the search stopped are still
        taken into the posterior.
        """
        force = float(force_n)
        lo, hi = self.force_range_n
        if not (math.isfinite(force) and lo - _ON_GRID_N <= force <= hi + _ON_GRID_N):
            raise ValueError(f"force {force_n} N is outside the search range {lo:g} to {hi:g} N")
        i = int(np.argmin(np.abs(self.forces_n - force)))
        if abs(self.forces_n[i] - force) <= _ON_GRID_N:
            likelihood = self._likelihood[0 if success else 1, i]
        else:
            p = success_probability(force, self.f50_grid_n[:, None], self.spread_grid_n[None, :], self.search.lapse)
            likelihood = p if success else 1.0 - p
        posterior = self._posterior * likelihood
        posterior /= posterior.sum()
        self._posterior = posterior
        total = float(posterior.sum())
        if not (math.isfinite(total) and total > 0):
            raise ArithmeticError("the posterior vanished: the outcomes contradict every boundary on the grid "
                                  "(a lapse of 0 allows no unexpected outcome)")
        self._history.append((force, bool(success)))
        self._next = None
        self._stopped = self._stop_reason()

    def _stop_reason(self) -> Optional[str]:
        n = len(self._history)
        if n >= self.search.min_trials and self.estimate_j50_width() < self.search.stop_width_ns:
            return "converged"
        if n >= self.search.budget:
            return "budget"
        return None

    # -- results --------------------------------------------------------------------------

    def posterior(self) -> np.ndarray:
        """Posterior probabilities on the grid, indexed [F50, spread]."""
        return self._posterior.copy()

    def estimate_j50_width(self) -> float:
        """Width (N·s) of the current 95 % credible interval of J50."""
        t = target_estimate(self.posterior(), self.f50_grid_n, self.spread_grid_n, self.duration_ms / 1000.0, 0.5)
        return t.high_ns - t.low_ns

    def estimate(self) -> SearchEstimate:
        """The boundary found so far: J50 and J90 with 95 % credible intervals, and every target."""
        post, d_s = self.posterior(), self.duration_ms / 1000.0
        probs = [0.5, 0.9] + [p for p in self.search.targets if p not in (0.5, 0.9)]
        found = {p: target_estimate(post, self.f50_grid_n, self.spread_grid_n, d_s, p) for p in probs}
        j50, j90 = found[0.5], found[0.9]
        return SearchEstimate(
            f50_n=j50.impulse_ns / d_s, j50_ns=j50.impulse_ns, ci_low_ns=j50.low_ns, ci_high_ns=j50.high_ns,
            j90_ns=j90.impulse_ns, ci90_low_ns=j90.low_ns, ci90_high_ns=j90.high_ns,
            trials=len(self._history), successes=sum(s for _, s in self._history), stopped=self._stopped,
            method=METHOD, duration_ms=self.duration_ms, force_range_n=self.force_range_n,
            at_range_end=range_end(j50.low_ns, j50.high_ns, self.f50_grid_n, d_s),
            targets=tuple(found[p] for p in self.search.targets),
        )

    @classmethod
    def replay(cls, search: PushSearch, duration_ms: float, force_range_n: tuple[float, float],
               history: Sequence[tuple[float, bool]], *, choose: bool = True) -> "SearchDesign":
        """A design that has seen ``history`` (force N, success) in order; continues identically."""
        design = cls(search, duration_ms, force_range_n, choose=choose)
        for force, success in history:
            design.update(force, success)
        return design

    @classmethod
    def for_protocol(cls, protocol: PushProtocol, duration_ms: float,
                     history: Sequence[tuple[float, bool]] = (), *, choose: bool = True) -> "SearchDesign":
        """The design of ``protocol``'s search for one duration (its force range and safety limit),
        replayed through ``history``: what a run resumes from and (``choose=False``) what the
        report estimates with."""
        duration_ms = float(duration_ms)
        return cls.replay(protocol.search, duration_ms, search_force_range(protocol, duration_ms), history,
                          choose=choose)
