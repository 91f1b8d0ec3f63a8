"""Small recipes for the environment tests (written into a test's tmp_path)."""
from __future__ import annotations

from pathlib import Path

#: Standing only, no pushes, no domain randomization: the nominal robot, as simulate runs it.
CALM = """\
schema_version: 1
kind: recipe
name: calm
reward: single_contact
control: {dt_s: 0.02, pd_dt_s: 0.0005}
episode: {duration_s: DURATION, end_on_fall: true}
commands:
  window_steps: [50, 50]
  categories: [standing]
  x_mps: [0, 0]
  y_mps: [0, 0]
  yaw_radps: [0, 0]
pushes: {probability_per_step: 0.0, force_n: [0, 0], duration_s: [0.02, 0.02], direction: horizontal}
"""

#: A push at every step that has none under way: 1500 N for 0.2 s, horizontal.
SHOVE = CALM.replace("pushes: {probability_per_step: 0.0, force_n: [0, 0], duration_s: [0.02, 0.02]",
                     "pushes: {probability_per_step: 1.0, force_n: [1500, 1500], duration_s: [0.2, 0.2]")


#: Single Contact's commands and windows, with no pushes, no randomization and no noise.
WALK = CALM.replace("""  window_steps: [50, 50]
  categories: [standing]
  x_mps: [0, 0]
  y_mps: [0, 0]
  yaw_radps: [0, 0]""", """  window_steps: [40, 100]
  categories: [standing, sagittal, lateral, rotating_in_place, omnidirectional]
  x_mps: [-0.5, 2.0]
  y_mps: [-0.5, 0.5]
  yaw_radps: [-0.5, 0.5]""")


def write_recipe(folder: Path, text: str = CALM, duration_s: float = 4.0, name: str = "calm.yaml") -> Path:
    """``text`` with its episode lasting ``duration_s``, as a file in ``folder``."""
    path = Path(folder) / name
    path.write_text(text.replace("DURATION", repr(float(duration_s))), encoding="utf-8")
    return path
