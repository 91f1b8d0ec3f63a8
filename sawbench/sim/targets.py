"""What a simulate run is aimed at: the campaign folder, the robot, the controller of each name.

- :func:`campaign_for`: the campaign folder of the command's arguments (a folder, or
  protocol files planned into ``--out``);
- :func:`controller_specs`: the campaign's controller names mapped to controller specs;
- :func:`robot_name`: the name a robot spec's records carry;
- :func:`profile_batch`: the robot profile's default lock-step batch;
- :func:`task_for`: the worker's task for one trial.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping

from ..errors import CampaignError, LookupFailed, SawbenchError
from ..trials.trial import TestName, Trial
from .profile import resolve_profile
from .seeding import trial_seed
from .worker import TrialTask

#: Used when neither the command line nor the campaign names a robot or a controller.
DEFAULT_ROBOT = "default-biped"
DEFAULT_CONTROLLER = "default"


def controller_specs(campaign, controller: "str | Mapping[str, str] | None") -> dict[str, str]:
    """Map each of the campaign's controller names to a controller spec.

    ``controller`` is a mapping name -> spec, a single spec (used for the only controller
    of the campaign, or for the campaign controller of that name), ``"NAME=SPEC"`` strings
    separated by commas, or None (each name is used as its own spec).
    """
    names = list(campaign.controllers)
    if controller is None:
        return {n: (DEFAULT_CONTROLLER if n == DEFAULT_CONTROLLER else n) for n in names}
    if isinstance(controller, str):
        if "=" in controller:
            pairs = [p.split("=", 1) for p in controller.split(",") if p.strip()]
            controller = {k.strip(): v.strip() for k, v in pairs}
        elif len(names) == 1:
            return {names[0]: controller}
        elif controller in names:
            return {controller: controller}
        else:
            raise CampaignError(f"campaign {campaign.path} has controllers {', '.join(names)}; "
                                f"say which one {controller!r} is, e.g. --controller {names[0]}={controller}")
    unknown = [k for k in controller if k not in names]
    if unknown:
        raise LookupFailed("campaign controller", unknown[0], names)
    return dict(controller)


def task_for(campaign, trial: Trial, robot_spec: str, controller_spec: str, campaign_seed: int,
             traces: bool = True) -> TrialTask:
    """The task that runs ``trial`` of ``campaign`` (its seed from the trial id)."""
    protocol = campaign.protocol_of(trial)
    return TrialTask(trial_id=trial.trial_id, trial=trial, protocol=protocol.model_dump(mode="json"),
                     robot=str(robot_spec), controller=str(controller_spec),
                     seed=trial_seed(campaign_seed, trial.trial_id), campaign_seed=int(campaign_seed),
                     work_definition=_work_definition(campaign) if trial.test == TestName.VELOCITY else None,
                     traces=traces)


def _work_definition(campaign) -> str | None:
    from ..protocols import EnergyProtocol
    for p in campaign.protocols.values():
        if isinstance(p, EnergyProtocol):
            return p.work_definition
    return None


def robot_name(robot_spec: str) -> str:
    """The name of the robot ``robot_spec`` (profile name or YAML) designates, for the records."""
    try:
        return resolve_profile(robot_spec).name
    except SawbenchError:
        raise
    except Exception:
        return Path(robot_spec).stem


def profile_batch(robot_spec: str) -> int:
    """The robot profile's default lock-step batch (1 when the profile cannot be read here: the
    worker that loads it reports why)."""
    try:
        return int(resolve_profile(robot_spec).batch)
    except SawbenchError:
        return 1


def controller_label(spec: str) -> str:
    """A campaign controller name for a spec: ``pkg.mod:make`` -> ``make``, ``a/b-c.yaml`` -> ``b_c``."""
    text = str(spec)
    base = text.rsplit(":", 1)[-1] if ":" in text and not Path(text).exists() else Path(text).stem
    label = re.sub(r"[^A-Za-z0-9_.]", "_", base).strip("_.") or "controller"
    return label if label[0].isalnum() else "c" + label


def campaign_for(targets: list[str | Path], out_dir: str | Path | None, robot: str | None,
                 controller: str | None, seed: int = 0) -> Path:
    """The campaign folder to simulate: ``targets`` is one campaign folder, or protocol files.

    For protocols, the campaign is planned into ``out_dir`` with one controller named
    after the spec; if ``out_dir`` already holds a campaign of the same protocols it is
    reused (resume), otherwise planning refuses to overwrite it.
    """
    from ..campaign import load_campaign, plan_campaign
    from ..campaign.schedule import plans_search
    from ..protocols import load_protocol, protocol_hash

    paths = [Path(t) for t in targets]
    if len(paths) == 1 and paths[0].is_dir():
        if out_dir is not None and Path(out_dir).resolve() != paths[0].resolve():
            raise CampaignError(f"--out is for planning from protocols; {paths[0]} is already a campaign folder")
        return paths[0]
    for p in paths:
        if p.is_dir():
            raise CampaignError(f"{p} is a folder: give one campaign folder, or protocol files")
    if out_dir is None:
        raise CampaignError("planning from protocols needs --out DIR for the campaign folder")
    out = Path(out_dir)
    if controller and "=" in controller:  # NAME=SPEC[,NAME=SPEC]: the campaign's names are given
        labels = [p.split("=", 1)[0].strip() for p in controller.split(",") if p.strip()]
    else:
        labels = [controller_label(controller or DEFAULT_CONTROLLER)]
    if (out / "campaign.yaml").exists():
        existing = load_campaign(out)
        protocols = [load_protocol(p) for p in paths]
        wanted = sorted(protocol_hash(p) for p in protocols)
        if sorted(existing.protocol_hashes.values()) == wanted and set(labels) <= set(existing.controllers):
            searched = any(plans_search(p, simulation=True) for p in protocols)
            if searched and not any(t.is_search_slot for t in existing.schedule):
                raise CampaignError(f"{out} was planned for hardware (the grid of the push protocol, not its "
                                    "search); choose another --out to simulate the search, or give the folder "
                                    "itself to simulate its grid")
            return out
        raise CampaignError(f"{out} holds a different campaign (other protocols or controllers); "
                            "choose another --out or give the campaign folder itself")
    plan_campaign(paths, labels, out, seed=seed, robot=robot or DEFAULT_ROBOT, simulation=True)
    return out
