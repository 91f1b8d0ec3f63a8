"""Synthetic campaigns as records DataFrames, with known effects and fixed seeds.

Each builder returns rows with the columns of ``sawbench.records.load_records`` that the
report needs. Push survival follows a logistic curve in impulse with a given J50 and
slope; trials follow the paper's procedure (5 per condition, stop at the first failure:
the rest of the condition is ``not_run``, never a failure).
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.special import expit

from sawbench.report.metrics.frame import BASE_COLUMNS, OPTIONAL_COLUMNS, TEST_COLUMNS

#: Every column a records table has (as load_records returns it), whichever test it holds.
COLUMNS = list(dict.fromkeys(list(BASE_COLUMNS) + [c for cols in TEST_COLUMNS.values() for c in cols]
                             + list(OPTIONAL_COLUMNS)))


def _frame(rows: list[dict]) -> pd.DataFrame:
    df = pd.DataFrame(rows)
    return df.reindex(columns=COLUMNS + [c for c in df.columns if c not in COLUMNS])

FORCES_N = (79, 100, 120, 150, 180, 214)
DURATIONS_MS = (200, 300, 400, 500)


def survival_probability(impulse_ns, j50: float, slope_per_ns: float = 0.15):
    """P(survive) = 1 / (1 + exp(slope * (J - J50))): 0.5 at J50, falling with impulse."""
    return expit(-slope_per_ns * (np.asarray(impulse_ns, float) - j50))


def push_records(rng: np.random.Generator, controllers: dict[str, float], *, source: str = "sim",
                 directions=("+y",), slope_per_ns: float = 0.15, forces=FORCES_N, durations=DURATIONS_MS,
                 trials: int = 5, stop_at_first_failure: bool = True, campaign_id: str = "synthetic",
                 duration_effect_per_ms: float = 0.0) -> pd.DataFrame:
    """Push trials for controllers {name: J50 (N·s)}.

    ``duration_effect_per_ms`` adds ``effect * (duration - 350 ms)`` to the logit of survival
    (a longer push at the same impulse is easier to survive when positive).
    """
    rows = []
    for ctrl, j50 in controllers.items():
        for d in directions:
            for f in forces:
                for t in durations:
                    impulse = f * t / 1000.0
                    logit = -slope_per_ns * (impulse - j50) + duration_effect_per_ms * (t - 350)
                    p = expit(logit)
                    fell_before = False
                    for r in range(1, trials + 1):
                        row = dict(campaign_id=campaign_id, trial_id=f"push-{ctrl}-{d}-{f}N-{t}ms-r{r}", test="push",
                                   controller=ctrl, source=source, direction=d, force_n=float(f),
                                   duration_ms=float(t), impulse_ns=impulse)
                        if fell_before and stop_at_first_failure:
                            rows.append({**row, "status": "not_run", "fell": None})
                            continue
                        fell = bool(rng.random() > p)
                        fell_before = fell_before or fell
                        rows.append({**row, "status": "done", "fell": fell})
    return _frame(rows)


def walk_records(rng: np.random.Generator, controllers: dict[str, float], *, source: str = "sim",
                 sd_m_s: float = 0.03, trials: int = 5, duration_s: float = 10.0, command_m_s: float = 1.0,
                 work_j_per_m: dict[str, float] | None = None, work_sd: float = 5.0, mass_kg: float | None = 48.0,
                 campaign_id: str = "synthetic") -> pd.DataFrame:
    """Velocity walks (with positive work) for controllers {name: mean velocity (m/s)}."""
    rows = []
    for ctrl, v in controllers.items():
        for r in range(1, trials + 1):
            vel = v + sd_m_s * rng.standard_normal()
            dist = vel * duration_s
            row = dict(campaign_id=campaign_id, trial_id=f"velocity-{ctrl}-r{r}", test="velocity", controller=ctrl,
                       source=source, status="done", velocity_x_m_s=command_m_s, velocity_y_m_s=0.0,
                       duration_s=duration_s, distance_m=dist, robot_mass_kg=mass_kg)
            if work_j_per_m is not None:
                row["positive_work_j"] = (work_j_per_m[ctrl] + work_sd * rng.standard_normal()) * dist
                row["work_definition"] = "positive_per_joint"
                row["measures_energy"] = True
            rows.append(row)
    return _frame(rows)


def rotation_records(rng: np.random.Generator, controllers: dict[str, tuple[float, float]], *, source: str = "sim",
                     durations=(1.0, 5.0), trials: int = 5, omega: float = 0.5, error_sd: float = 1.0,
                     drift_sd: float = 0.01, campaign_id: str = "synthetic") -> pd.DataFrame:
    """Rotation trials for controllers {name: (mean angular error deg, mean drift m)}."""
    rows = []
    for ctrl, (err, drift) in controllers.items():
        for dur in durations:
            for r in range(1, trials + 1):
                rows.append(dict(campaign_id=campaign_id, trial_id=f"rotation-{ctrl}-{dur}s-r{r}", test="rotation",
                                 controller=ctrl, source=source, status="done", omega_rad_s=omega, duration_s=dur,
                                 angle_error_deg=err + error_sd * rng.standard_normal(),
                                 drift_m=abs(drift + drift_sd * rng.standard_normal())))
    return _frame(rows)


def campaign(*frames: pd.DataFrame) -> pd.DataFrame:
    """Concatenate record frames into one records table."""
    return pd.concat(frames, ignore_index=True)
