"""``bench_train.py --zero-action``: how long the default biped holds its default pose (a zero
action) under each of the Single Contact recipe's randomizations alone, pushes off, and under
all of them (the table of docs/train.md, "What the authors' randomization asks of the biped")."""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
PARTS = {
    "none": "",
    "torque delay 2-3.5 ms": "domain_randomization: {torque_delay_s: [0.002, 0.0035]}\n",
    "damping x 0.5-3.5": "domain_randomization: {per_body: true, damping_scale_range: [0.5, 3.5]}\n",
    "policy rate jitter 0-5 Hz": "RATE",
    "motor strength 0.9-1": "domain_randomization: {motor_strength_range: [0.9, 1.0]}\n",
    "mass x 0.75-1.25 per body": "domain_randomization: {per_body: true, mass_scale_range: [0.75, 1.25]}\n",
    "encoder offsets +-0.05 rad": "domain_randomization: {encoder_offset_rad: 0.05}\n",
    "floor tilt +-0.05 rad": "domain_randomization: {floor_tilt_rad: 0.05}\n",
    "centre of mass +-5 cm per body": "domain_randomization: {per_body: true, com_offset_m: 0.05}\n",
}


def _lengths(recipe: Path, seeds) -> list[int]:
    import gymnasium

    import sawbench.envs  # noqa: F401
    env = gymnasium.make("sawbench/SaW-v0", robot="default-biped", recipe=str(recipe)).unwrapped
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        n = 0
        while True:
            _, _, terminated, truncated, _ = env.step(np.zeros(12))
            n += 1
            if terminated or truncated:
                break
        out.append(n)
    return out


def zero_action(seeds: int = 6) -> int:
    """Print the episode lengths of each randomization alone and of the whole recipe."""
    sys.path.insert(0, str(REPO / "tests" / "envs"))
    from recipes import CALM

    calm = CALM.replace("DURATION", "16.0")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "r.yaml"
        print(f"zero action, default biped, pushes off, seeds 0-{seeds - 1} (episode length, control steps)")
        for name, extra in PARTS.items():
            text = (calm.replace("control: {dt_s: 0.02, pd_dt_s: 0.0005}",
                                 "control: {dt_s: 0.02, pd_dt_s: 0.0005, rate_jitter_hz: [0, 5]}")
                    if extra == "RATE" else calm + extra)
            path.write_text(text, encoding="utf-8")
            print(f"  {name:32s} {_lengths(path, range(seeds))}")
        sc = (REPO / "recipes" / "sc.yaml").read_text(encoding="utf-8")
        path.write_text(sc.replace("probability_per_step: 0.01", "probability_per_step: 0.0"), encoding="utf-8")
        lengths = _lengths(path, range(2 * seeds))
        print(f"  {'all (sc, pushes off), seeds 0-' + str(2 * seeds - 1):32s} {lengths}, mean {np.mean(lengths):.0f}")
    return 0
