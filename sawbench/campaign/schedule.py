"""Expanding protocols x controllers into an ordered schedule of trials.

Order (the ``order`` column, 1-based, the order to run the trials in):

- Tests run in the order the protocols were given.
- Push, ``ascending_impulse`` (the paper's escalation): per direction (protocol order),
  conditions from the weakest impulse to the strongest (ties: smaller force first).
  ``random``: conditions shuffled with the seed.
- All repeats of a condition are consecutive (the stop rule acts within a condition).
- Several controllers are counterbalanced in ABBA blocks: the k-th condition is run by
  the controllers in the given order when k is even and in reverse order when k is odd,
  so slow drifts (battery, temperature, wear) do not fall on one controller.
"""
from __future__ import annotations

import random
from dataclasses import dataclass, field

from ..errors import ValidationError
from ..protocols import EnergyProtocol, Protocol, PushProtocol, RotationProtocol, VelocityProtocol
from ..trials.trial import SCHEDULE_COLUMNS, Trial, impulse_ns
from . import ids


@dataclass
class Condition:
    """One setting of one test, repeated ``repeats`` times."""

    test: str
    protocol: str
    condition_id: str
    params: dict
    repeats: int
    stop_rule: str = "none"
    sort_key: tuple = field(default=())


def _push_conditions(p: PushProtocol, seed: int) -> list[Condition]:
    out = []
    for d_i, direction in enumerate(p.directions):
        conds = []
        for f in p.forces:
            for dur in p.durations_ms:
                force = f.newtons
                conds.append(Condition(
                    "push", p.name, ids.push_condition(direction, force, dur),
                    {"direction": direction, "force_n": round(force, 4), "mass_kg": f.mass_kg,
                     "duration_ms": float(dur)},
                    p.trials_per_condition, p.stop_rule, (d_i, impulse_ns(force, dur), force, dur)))
        conds.sort(key=lambda c: c.sort_key)
        out.extend(conds)
    if p.order == "random":
        random.Random(f"{seed}:{p.name}").shuffle(out)
    return out


def _rotation_conditions(p: RotationProtocol) -> list[Condition]:
    return [Condition("rotation", p.name, ids.rotation_condition(p.omega_rad_s, d),
                      {"omega_rad_s": float(p.omega_rad_s), "duration_s": float(d)},
                      p.trials) for d in p.durations_s]


def _walk_condition(p: VelocityProtocol | EnergyProtocol, test: str, measures_energy: bool) -> Condition:
    return Condition(test, p.name, ids.walk_condition(p.velocity_x_m_s, p.velocity_y_m_s, p.duration_s),
                     {"velocity_x_m_s": float(p.velocity_x_m_s), "velocity_y_m_s": float(p.velocity_y_m_s),
                      "duration_s": float(p.duration_s), "measures_energy": measures_energy}, p.trials)


def conditions_for(protocols: list[Protocol], seed: int) -> list[Condition]:
    """All conditions of the campaign in run order (before controller interleaving).

    An energy protocol whose walk equals a velocity protocol's (and that allows sharing)
    adds no trials: the velocity trials are flagged ``measures_energy``.
    """
    velocity = [p for p in protocols if isinstance(p, VelocityProtocol)]
    shared = {p.name for p in protocols if isinstance(p, EnergyProtocol)
              and p.share_velocity_walk and any(v.same_walk(p) for v in velocity)}
    shared_walks = [p for p in protocols if isinstance(p, EnergyProtocol) and p.name in shared]
    out: list[Condition] = []
    for p in protocols:
        if isinstance(p, PushProtocol):
            out.extend(_push_conditions(p, seed))
        elif isinstance(p, RotationProtocol):
            out.extend(_rotation_conditions(p))
        elif isinstance(p, VelocityProtocol):
            out.append(_walk_condition(p, "velocity", any(e.same_walk(p) for e in shared_walks)))
        elif isinstance(p, EnergyProtocol) and p.name not in shared:
            out.append(_walk_condition(p, "energy", True))
    return out


def build_schedule(protocols: list[Protocol], controllers: list[str], seed: int = 0) -> list[Trial]:
    """The planned trials in run order (``order`` from 1)."""
    rows: list[Trial] = []
    for k, cond in enumerate(conditions_for(protocols, seed)):
        block = controllers if k % 2 == 0 else list(reversed(controllers))
        for controller in block:
            for rep in range(1, cond.repeats + 1):
                rows.append(Trial(
                    order=len(rows) + 1, trial_id=ids.trial_id(cond.test, controller, cond.condition_id, rep),
                    test=cond.test, protocol=cond.protocol, controller=controller, repeat=rep,
                    condition_id=cond.condition_id, stop_rule=cond.stop_rule, **cond.params))
    seen: dict[str, Trial] = {}
    for row in rows:
        first = seen.setdefault(row.trial_id, row)
        if first is not row:
            raise ValidationError(
                f"protocols {first.protocol!r} and {row.protocol!r} plan the same trial {row.trial_id!r}"
                if first.protocol != row.protocol else
                f"protocol {row.protocol!r} plans trial {row.trial_id!r} twice (two settings that are equal "
                "to 0.01 of their unit)")
    return rows


NUMERIC_COLUMNS = ["order", "repeat", "force_n", "mass_kg", "duration_ms", "impulse_ns", "omega_rad_s", "duration_s",
                   "commanded_rotation_deg", "velocity_x_m_s", "velocity_y_m_s", "commanded_distance_m"]


def schedule_frame(trials: list[Trial]):
    """The trials as a DataFrame with the schedule.csv columns: ids and names as text, settings as numbers."""
    import pandas as pd
    data = {c: [getattr(t, c) for t in trials] for c in SCHEDULE_COLUMNS}
    df = pd.DataFrame(data, columns=SCHEDULE_COLUMNS)
    for c in NUMERIC_COLUMNS:
        df[c] = pd.to_numeric(df[c], errors="coerce")
    df["measures_energy"] = df["measures_energy"].astype(bool)
    for c in ("trial_id", "test", "protocol", "controller", "condition_id", "stop_rule"):
        df[c] = df[c].astype(str)
    df["direction"] = df["direction"].fillna("").astype(str)
    return df
