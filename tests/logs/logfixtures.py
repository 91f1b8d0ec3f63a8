"""Builders of small synthetic motor logs shared by the log tests."""
from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pandas as pd

LEG = ["hip-roll", "hip-yaw", "hip-pitch", "knee", "toe-a", "toe-b"]
ARM = ["shoulder-roll", "shoulder-pitch", "shoulder-yaw", "elbow"]
# LLAPI motor order: legs first, then arms (roadrunner-digit-interface.md §7).
LLAPI_MOTORS = ([f"left-leg/{j}" for j in LEG] + [f"right-leg/{j}" for j in LEG]
                + [f"left-arm/{j}" for j in ARM] + [f"right-arm/{j}" for j in ARM])


def default_frame(n: int = 201, motors: tuple[str, ...] = ("hip", "knee"), rate_hz: float = 100.0,
                  walk_s: tuple[float, float] | None = (0.5, 1.5), seed: int = 0) -> pd.DataFrame:
    """A log in the default layout: sinusoidal torque and velocity per motor, optional command."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    data = {"time_s": t}
    for j, m in enumerate(motors):
        data[f"{m}.torque_nm"] = 20 * np.sin(2 * math.pi * t + j) + rng.normal(0, 0.5, n)
        data[f"{m}.velocity_rad_s"] = 2 * np.sin(2 * math.pi * t + j + 0.7) + rng.normal(0, 0.05, n)
    if walk_s is not None:
        data["command"] = np.where((t >= walk_s[0]) & (t < walk_s[1]), "walk", "stand")
    return pd.DataFrame(data)


def roadrunner_parts(folder: Path, seconds_per_part: tuple[float, ...] = (1.5, 2.0), walk_s=(1.0, 3.0),
                     vx: float = 1.0, numpy_values: bool = False, nested: bool = False) -> dict:
    """Write ``logdata_part<k>.pkl`` files as digit_udp.py does; return the expected arrays.

    LLAPI samples at 2 kHz, policy steps at 50 Hz (every 40th LLAPI sample), the
    x-velocity command ``vx`` for policy steps in [walk_s[0], walk_s[1]), zero otherwise.
    """
    folder.mkdir(parents=True, exist_ok=True)
    start, out_t, out_tau, out_vel = 0, [], [], []
    for k, seconds in enumerate(seconds_per_part):
        n = round(seconds * 2000)
        idx = np.arange(start, start + n)
        t = 100.0 + idx * 0.0005  # LLAPI time does not start at zero
        tau = np.column_stack([10 * np.sin(2 * math.pi * 1.2 * t + j) for j in range(len(LLAPI_MOTORS))])
        vel = np.column_stack([3 * np.sin(2 * math.pi * 1.2 * t + j + 0.5) for j in range(len(LLAPI_MOTORS))])
        policy_t = t[::40]
        rel = policy_t - 100.0
        x_cmd = np.where((rel >= walk_s[0] - 1e-9) & (rel < walk_s[1] - 1e-9), vx, 0.0)
        conv = (lambda a: [np.float64(v) for v in a]) if numpy_values else (lambda a: [float(v) for v in a])
        motor = {
            "torque": {m: conv(tau[:, j]) for j, m in enumerate(LLAPI_MOTORS)},
            "velocity": {m: conv(vel[:, j]) for j, m in enumerate(LLAPI_MOTORS)},
            "power": {m: conv(tau[:, j] * vel[:, j]) for j, m in enumerate(LLAPI_MOTORS)},
            "position": {m: [0.0] * n for m in LLAPI_MOTORS},
        }
        llapi = {"time": conv(t), "battery charge": [90.0] * n,
                 "joint/position": {"left-leg/shin": [0.0] * n}, "base/translation": {"x": [0.0] * n}}
        if nested:
            llapi["motor"] = motor
        else:
            llapi.update({f"motor/{key}": value for key, value in motor.items()})
        inputs = {"base-orientation-w": [1.0] * policy_t.size, "left-foot-a-pos": [0.0] * policy_t.size,
                  "x-velocity": conv(x_cmd), "y-velocity": [0.0] * policy_t.size,
                  "turn-rate": [0.0] * policy_t.size}
        data = {"time": conv(policy_t), "orient add": [0.0] * policy_t.size, "input": inputs,
                "output": {"left-hip-roll": [0.0] * policy_t.size}, "llapi": llapi,
                "delay": [0.0] * policy_t.size, "flags": []}
        with open(folder / f"logdata_part{k}.pkl", "wb") as fh:
            pickle.dump(data, fh)
        start += n
        out_t.append(t), out_tau.append(tau), out_vel.append(vel)
    return {"time": np.concatenate(out_t), "torque": np.vstack(out_tau), "velocity": np.vstack(out_vel),
            "walk_s": (100.0 + walk_s[0], 100.0 + walk_s[1])}
