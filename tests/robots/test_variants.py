"""The default biped's two controller variants (``default``, ``default-quick``).

docs/default-biped.md says they differ only in the walking step time (0.40 s against
0.36 s), so the quick one steps at a higher cadence, covers more ground for the same
command and spends more positive motor work per metre. These tests measure exactly
that in one short walk each on a SimRobot through the procedures' episode loop
(``biped_runs.run``), from MuJoCo's state (sole touch sensors, centre of mass, drive
torque times joint velocity in the trial's trace), not from the controller's own
bookkeeping.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from sawbench.robots.default_biped.controller import VARIANTS, DefaultBipedController, make_variant
from sawbench.robots.default_biped.controller.gait import STEP_S
from sawbench.robots.default_biped.controller.variants import QUICK_STEP_S
from sawbench.sim.controller import Command

sys.path.insert(0, str(Path(__file__).resolve().parent))  # biped_runs
from biped_runs import run  # noqa: E402

WALK_S = 6.0
COMMAND_AT_S = 0.5


def _touchdowns(time_s: np.ndarray, touch_n: np.ndarray, threshold_n: float) -> np.ndarray:
    """Times at which either sole's touch force rises through ``threshold_n``."""
    loaded = touch_n > threshold_n
    rises = [np.flatnonzero(np.diff(loaded[:, k].astype(int)) == 1) + 1 for k in range(loaded.shape[1])]
    return np.sort(np.concatenate([time_s[i] for i in rises]))


@pytest.fixture(scope="module")
def walks() -> dict[str, dict]:
    """One 1 m/s walk per variant (command from 0.5 s to the end, 6 s in all)."""
    out = {}
    for name in ("default", "default-quick"):
        r = run(make_variant(name), [(COMMAND_AT_S, Command(vx_m_s=1.0))], seconds=WALK_S, energy=True)
        assert not r["fell"], f"{name} fell: {r['fall_reason']} at {r['fall_time_s']} s"
        weight_n = 47.2 * 9.81
        steps = _touchdowns(r["time_s"], r["touch_n"], 0.2 * weight_n)
        walking = steps[steps > 2.0]  # after the walk start and the command ramp
        distance = float(r["com"][-1, 0] - r["com"][0, 0])
        out[name] = dict(step_period_s=float(np.median(np.diff(walking))), distance_m=distance,
                         j_per_m=r["positive_work_j"] / distance, lateral_m=float(r["com"][-1, 1]))
    return out


def test_variants_are_registered_by_name_in_the_robot_profile():
    from sawbench.sim.profile import resolve_profile

    profile = resolve_profile("default_biped")
    assert set(VARIANTS) <= set(profile.controllers)
    assert profile.default_controller == "default"
    assert make_variant("default").step_s == STEP_S == 0.40
    assert make_variant("default-quick").step_s == QUICK_STEP_S == 0.36
    # everything but the walking step time is the same configuration
    base, quick = make_variant("default"), make_variant("default-quick")
    assert (base.recovery_step_s, base.recovery_stepping, base.walk_pelvis_m) == (
        quick.recovery_step_s, quick.recovery_stepping, quick.walk_pelvis_m)
    with pytest.raises(KeyError, match="default-quick"):
        make_variant("default-slow")


def test_variant_names_resolve_to_their_configuration_through_the_registry():
    from sawbench.sim.registry import resolve_controller
    from sawbench.sim.robot import SimRobot

    robot = SimRobot.from_profile("default_biped")
    quick = resolve_controller("default-quick", robot)
    assert isinstance(quick, DefaultBipedController) and quick.step_s == pytest.approx(0.36)
    assert resolve_controller("default", robot).step_s == pytest.approx(0.40)


def test_quick_variant_steps_at_a_higher_cadence(walks):
    base, quick = walks["default"]["step_period_s"], walks["default-quick"]["step_period_s"]
    # a step ends when the sole is loaded, a little before the nominal single-support time
    assert 0.35 <= base <= 0.41
    assert 0.32 <= quick <= 0.37
    assert base - quick >= 0.015


def test_quick_variant_covers_more_ground_for_the_same_command(walks):
    assert walks["default-quick"]["distance_m"] >= walks["default"]["distance_m"] + 0.15
    for w in walks.values():
        assert abs(w["lateral_m"]) < 0.3


def test_quick_variant_spends_more_motor_work_per_metre(walks):
    # measured 196 against 228 J/m in this walk (16 % more); the margin asks for 8 %
    assert walks["default-quick"]["j_per_m"] >= 1.08 * walks["default"]["j_per_m"]
