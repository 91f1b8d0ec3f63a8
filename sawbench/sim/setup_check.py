"""``sawbench simulate --check``: the checks of a simulate run's robot and controllers, printed.

The command's arguments name the robot and controllers as for a run
(:func:`check_targets`); each pair is checked by :func:`sawbench.sim.checker.check_setup`.
"""
from __future__ import annotations

from pathlib import Path

from .checker import check_setup
from .targets import DEFAULT_CONTROLLER, DEFAULT_ROBOT, controller_specs


def check_targets(targets: list, robot: "str | None", controller: "str | None", echo) -> bool:
    """``sawbench simulate --check``: check the robot and controller(s) a simulate run would use.

    ``targets``, ``robot`` and ``controller`` are the command's arguments: the robot is
    ``robot``, else a campaign folder's robot, else the default; the controllers are the
    specs of ``controller`` (``NAME=SPEC,...`` or one spec), else the campaign's, else the
    default. ``echo`` prints one line. Returns True when no problem was found.
    """
    campaign = None
    if len(targets) == 1 and Path(targets[0]).is_dir():
        from ..campaign import load_campaign
        campaign = load_campaign(targets[0])
    robot_spec = str(robot or (campaign.robot if campaign is not None else None) or DEFAULT_ROBOT)
    if campaign is not None:
        specs = list(controller_specs(campaign, controller).values())
    elif controller and "=" in controller:
        specs = [p.split("=", 1)[1].strip() for p in controller.split(",") if p.strip()]
    else:
        specs = [controller or DEFAULT_CONTROLLER]
    ok = True
    for spec in specs:
        problems, notes = check_setup(robot_spec, spec)
        echo(f"robot {robot_spec}, controller {spec}: " + ("ok" if not problems else f"{len(problems)} problem(s)"))
        for line in problems:
            echo(f"  problem: {line}")
        for line in notes:
            echo(f"  {line}")
        ok = ok and not problems
    return ok
