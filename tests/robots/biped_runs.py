"""Short runs of the default biped as ``sawbench simulate`` runs it: on a SimRobot, through the episode loop.

:func:`run` builds the robot from its profile (drive law, torque limits, fall criteria of
``profile.yaml``), steps it with :class:`sawbench.sim.procedures.Episode`, the loop every
procedure uses, switches the command at given times, pulls at the rope point as the push
procedure does (:meth:`SimRobot.set_external_force`), and samples what the tests measure
from MuJoCo's state after every controller period. The positive motor work comes from
the run's trace, integrated by the code that integrates hardware logs
(:func:`sawbench.sim.procedures.trace_energy`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from sawbench.sim.controller import STAND, Command
from sawbench.sim.procedures import Episode, trace_energy
from sawbench.sim.robot import SimRobot
from sawbench.sim.trace import TraceRecorder

PROFILE = "default_biped"


@dataclass(frozen=True)
class Push:
    """A horizontal pull at the rope point: world-frame force (N), onset and duration (s)."""

    force_n: tuple[float, float]
    onset_s: float
    duration_s: float


def run(controller, command_schedule: Sequence[tuple[float, Command]] = (), push: Push | None = None,
        seconds: float = 5.0, seed: int = 0, energy: bool = False) -> dict:
    """Simulate ``seconds`` of ``controller`` on the default biped; stops at the first fall.

    ``command_schedule``: (start time s, Command) pairs, stand before the first. Returns
    ``time_s``, ``base_xy``, ``yaw`` (unwrapped), ``com`` (whole-body centre of mass),
    ``touch_n`` (left and right sole touch sensors), sampled after every controller period
    (the first sample at reset); ``fell``, ``fall_time_s``, ``fall_reason`` (the profile's
    criteria, :meth:`SimRobot.fall_reason`); with ``energy``, ``positive_work_j`` (the
    paper's positive motor work over the whole run, from the trace's per-step rows).
    """
    robot = SimRobot.from_profile(PROFILE)
    trace = TraceRecorder(robot)
    ep = Episode(robot, controller, seed, trace=trace)
    model, data = robot.model, robot.data
    touch = [int(model.sensor_adr[model.sensor(f"{side}_foot_touch").id]) for side in ("left", "right")]
    samples: dict[str, list] = {"time_s": [], "base_xy": [], "yaw": [], "com": [], "touch_n": []}
    fall: dict = {}

    def sample(e: Episode) -> bool:
        samples["time_s"].append(e.time_s)
        samples["base_xy"].append(robot.base_position()[:2])
        samples["yaw"].append(robot.base_yaw())
        samples["com"].append(data.subtree_com[robot.base_id].copy())
        samples["touch_n"].append(data.sensordata[touch].copy())
        reason = robot.fall_reason()
        if reason is not None:
            fall.update(reason=reason, time_s=e.time_s)
            return True
        return False

    # the times at which something changes, and what holds from each on
    changes = {0.0, seconds} | {float(t) for t, _ in command_schedule}
    if push is not None:
        changes |= {push.onset_s, push.onset_s + push.duration_s}
    times = sorted(t for t in changes if 0.0 <= t <= seconds)
    sample(ep)
    for start, end in zip(times, times[1:]):
        ep.command = STAND
        for t, command in command_schedule:
            if start >= t:
                ep.command = command
        pulling = push is not None and push.onset_s <= start < push.onset_s + push.duration_s
        robot.set_external_force(np.array([*push.force_n, 0.0]) if pulling else None)
        if ep.run(ep.steps_for(end) - ep.step, sample, dense=energy):
            break
    robot.set_external_force(None)
    ep.finish()
    out = {k: np.array(v) for k, v in samples.items()}
    out["yaw"] = np.unwrap(out["yaw"])
    out.update(fell=bool(fall), fall_time_s=fall.get("time_s"), fall_reason=fall.get("reason"))
    if energy:
        out["positive_work_j"] = trace_energy(trace, (0.0, ep.time_s), "positive_per_joint").work_j
    return out
