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


#: Where the third-party robots are read from (beside the repository), unless their variables are set.
SHARED = REPO.parent / "shared" / "third_party"
ROBOTS = (("default-biped", None, None), ("digit", "SAWBENCH_DIGIT_DIR", "roadrunner-digit"),
          ("booster-t1", "SAWBENCH_T1_DIR", "booster-t1"))


def concentration(masses: np.ndarray) -> float:
    """``sqrt(sum m_i^2) / sum m_i``: with a per-body draw of spread ``s`` (independent, equal for
    every body) the whole body's mass, and its centre of mass under per-body offsets, vary with
    the spread ``s`` times this."""
    m = np.asarray(masses, dtype=float)
    return float(np.sqrt(np.sum(m ** 2)) / np.sum(m))


def mass_spread() -> int:
    """Print how the Single Contact recipe's per-body mass and centre-of-mass draws move each
    robot's whole body, and the default biped's ranges that move it as much as Digit's."""
    import os

    from sawbench.reward import shipped_recipe
    from sawbench.sim.robot import SimRobot

    d = shipped_recipe("sc").domain_randomization      # the authors' ranges (no robot's own)
    mass_half = (d.mass_scale_range[1] - d.mass_scale_range[0]) / 2
    rows = {}
    print(f"per-body draws of the sc recipe: mass x U({d.mass_scale_range[0]}, {d.mass_scale_range[1]}), "
          f"centre of mass + U(-{d.com_offset_m}, {d.com_offset_m}) m per axis")
    print(f"  {'robot':14s} {'bodies':>6} {'mass kg':>8} {'heaviest':>8} {'concentration':>13} "
          f"{'whole-body mass sd':>18} {'whole-body CoM sd':>17}")
    for name, var, folder in ROBOTS:
        if var is not None and not os.environ.get(var) and (SHARED / folder).is_dir():
            os.environ[var] = str(SHARED / folder)
        try:
            sim = SimRobot.from_profile(name)
        except Exception as exc:          # a robot whose model is not installed
            print(f"  {name:14s} not available ({str(exc).splitlines()[0]})")
            continue
        m = sim.model.body_mass[1:]
        k = rows[name] = concentration(m)
        uniform_sd = 1 / np.sqrt(3)     # of U(-1, 1)
        print(f"  {name:14s} {len(m):>6} {m.sum():>8.1f} {m.max():>8.1f} {k:>13.3f} "
              f"{100 * mass_half * uniform_sd * k:>16.1f} % {100 * d.com_offset_m * uniform_sd * k:>14.2f} cm")
    if "digit" in rows:
        ratio = rows["digit"] / rows["default-biped"]
        print(f"the default biped's ranges that move its whole body as much as Digit's: mass x "
              f"[{1 - mass_half * ratio:.3f}, {1 + mass_half * ratio:.3f}], centre of mass +-{d.com_offset_m * ratio:.4f} m")
    return 0
