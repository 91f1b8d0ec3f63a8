"""The campaign folder: the unit users copy, archive and share.

Layout (all written by :func:`plan_campaign`)::

    campaign.yaml    resolved protocols + hashes, controllers, seed, robot, versions
    schedule.csv     one row per planned trial, in run order (see schedule.SCHEDULE_COLUMNS)
    results.csv      blank template with the measurement columns, for `record --import`
    sheets/          printable HTML trial sheets, one per test and controller, and one in run order
    store.sqlite     the record store, created empty
"""
from __future__ import annotations

import csv
import hashlib
import io
import shutil
import uuid
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import yaml

from .. import __version__
from ..errors import CampaignError, SawbenchWarning, ValidationError, brief
from ..protocols import Protocol, load_protocol, protocol_from_data, protocol_hash
from ..protocols.models import PROTOCOL_SCHEMA_VERSION
from ..outputs import staging_folder, swap_into_place, write_manifest
from ..yamlio import load_yaml
from ..store import STORE_FILE, Store
from ..trials.fields import RESULT_COLUMNS
from ..trials.trial import SCHEDULE_COLUMNS, Trial
from . import ids
from .integrity import problems_of
from .replacing import refuse_replacing
from .schedule import MAX_TRIALS, build_schedule, read_schedule, schedule_frame, schedule_text, trials_of

CAMPAIGN_SCHEMA_VERSION = 1


@dataclass
class Campaign:
    """A planned campaign, as read from its folder."""

    path: Path
    campaign_id: str
    protocols: dict[str, Protocol]
    protocol_hashes: dict[str, str]
    controllers: list[str]
    seed: int
    robot: str | None
    operator: str | None
    created_at: str
    sawbench_version: str
    columns: dict = field(default_factory=dict, repr=False)  # the schedule, typed, column by column
    #: What in the folder no longer matches campaign.yaml (see :mod:`sawbench.campaign.integrity`).
    problems: list[str] = field(default_factory=list)

    @cached_property
    def schedule(self) -> list[Trial]:
        """The planned trials in run order (built from the typed columns on first use)."""
        return trials_of(self.columns)

    @cached_property
    def _by_id(self) -> dict[str, Trial]:
        return {t.trial_id: t for t in self.schedule}

    def trial(self, trial_id: str) -> Trial:
        """The planned trial with this id; unknown ids list close matches."""
        found = self._by_id.get(trial_id)
        if found is not None:
            return found
        import difflib
        close = difflib.get_close_matches(trial_id, list(self._by_id), n=5) if len(trial_id) <= 200 else []
        hint = f"; did you mean {', '.join(close)}?" if close else f"; see {self.path / 'schedule.csv'}"
        raise CampaignError(f"unknown trial {brief(trial_id)} in campaign {self.path}{hint}")

    def protocol_of(self, trial: Trial) -> Protocol:
        """The protocol a trial was planned from."""
        return self.protocols[trial.protocol]

    def schedule_frame(self):
        """The schedule as a pandas DataFrame: ids and names as text, settings as numbers."""
        return schedule_frame(self.columns)

    @property
    def n_trials(self) -> int:
        """How many trials are planned (without building them)."""
        return len(self.columns.get("trial_id", ()))


def _results_csv(trials: list[Trial]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=RESULT_COLUMNS, lineterminator="\n")
    w.writeheader()
    for t in trials:
        w.writerow({"trial_id": t.trial_id, "test": t.test, "controller": t.controller,
                    "condition_id": t.condition_id, "repeat": t.repeat})
    return buf.getvalue()


def _validate_controllers(controllers: list[str]) -> None:
    if not controllers:
        raise ValidationError("at least one --controller is needed")
    for c in controllers:
        if not ids.CONTROLLER_NAME.match(c):
            raise ValidationError(f"controller name {c!r}: use letters, digits, '_' and '.', starting with a "
                                  "letter or digit (it becomes part of the trial ids)")
    if len(set(controllers)) != len(controllers):
        raise ValidationError(f"controller names repeat: {controllers}")


def plan_campaign(protocol_paths: list[str | Path], controllers: list[str], out_dir: str | Path, *,
                  seed: int = 0, robot: str | None = None, operator: str | None = None,
                  force: bool = False, protocols: list[Protocol] | None = None,
                  max_trials: int = MAX_TRIALS, simulation: bool = False) -> Campaign:
    """Validate the protocols and write a campaign folder; returns the :class:`Campaign`.

    ``simulation``: the campaign is planned to be simulated, so a push protocol with a
    ``search:`` section plans adaptive search slots instead of its grid (see
    :func:`~sawbench.campaign.schedule.build_schedule`).

    Everything is validated before anything is written; the folder is written to a
    temporary sibling and moved into place, so a failure leaves nothing half-written.
    Refuses an existing campaign folder unless ``force``, and a campaign of more than
    ``max_trials`` trials (counted before anything is expanded).
    """
    out = Path(out_dir)
    loaded = list(protocols or []) + [load_protocol(p) for p in protocol_paths]
    if not loaded:
        raise ValidationError("no protocol given")
    names = [p.name for p in loaded]
    if len(set(names)) != len(names):
        raise ValidationError(f"protocol names repeat: {names}; give each protocol file a distinct `name:`")
    _validate_controllers(controllers)
    if out.exists() and not out.is_dir():
        raise CampaignError(f"{out} exists and is not a folder")
    if out.exists() and any(out.iterdir()):
        if not force:
            raise CampaignError(f"{out} already exists and is not empty; use --force to replace it")
        if not (out / "campaign.yaml").exists():
            raise CampaignError(f"{out} is not a campaign folder; refusing to replace it even with --force")
        refuse_replacing(out)

    rows = build_schedule(loaded, controllers, seed, max_trials, simulation)
    schedule = schedule_text(rows)
    meta = {
        "schema_version": CAMPAIGN_SCHEMA_VERSION,
        "campaign_id": uuid.uuid4().hex[:12],
        "created_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "sawbench_version": __version__,
        "seed": seed,
        "robot": robot,
        "operator": operator,
        "controllers": list(controllers),
        "schedule_sha256": hashlib.sha256(schedule.encode("utf-8")).hexdigest(),
        "protocols": [{"name": p.name, "hash": protocol_hash(p), "resolved": p.model_dump(mode="json")}
                      for p in loaded],
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = staging_folder(out)
    try:
        (tmp / "campaign.yaml").write_text(yaml.safe_dump(meta, sort_keys=False, allow_unicode=True), encoding="utf-8")
        with open(tmp / "schedule.csv", "w", encoding="utf-8", newline="") as fh:
            fh.write(schedule)  # as hashed: no newline translation
        (tmp / "results.csv").write_text(_results_csv(rows), encoding="utf-8")
        Store.create(tmp, campaign_id=meta["campaign_id"]).close()
        campaign = load_campaign(tmp)
        from .sheets import write_sheets
        write_sheets(campaign, tmp / "sheets", folder_name=out.name)  # the final name, not the staging one
        write_manifest(tmp, [p for p in tmp.rglob("*") if p.is_file() and not p.name.startswith("store.sqlite-")],
                       hashes=True, unhashed=(STORE_FILE,))
        swap_into_place(tmp, out)  # at every moment one complete campaign exists
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return load_campaign(out)


def load_campaign(path: str | Path, *, check: bool = True) -> Campaign:
    """Read a campaign folder written by :func:`plan_campaign`.

    The folder is checked against campaign.yaml (:mod:`sawbench.campaign.integrity`): a
    ``schedule.csv`` or a protocol changed after planning is a :class:`CampaignError`
    listing what differs, unless ``check`` is False (the report): then each problem is a
    :class:`~sawbench.errors.SawbenchWarning`. They are kept in :attr:`Campaign.problems`.
    """
    path = Path(path)
    meta_file = path / "campaign.yaml"
    if not meta_file.exists():
        raise CampaignError(f"{path}: not a campaign folder (no campaign.yaml); make one with `sawbench plan`")
    meta: dict[str, Any] = load_yaml(meta_file)[0]
    required = ("campaign_id", "created_at", "controllers", "protocols")
    if not isinstance(meta, dict) or any(k not in meta for k in required) or not isinstance(meta["protocols"], list):
        raise CampaignError(f"{meta_file}: not a campaign description written by `sawbench plan` "
                            f"(expected the fields {', '.join(required)})")
    if not (path / "schedule.csv").exists():
        raise CampaignError(f"{path}: schedule.csv is missing; the campaign folder is incomplete")
    version = meta.get("schema_version", 0)
    if not isinstance(version, int) or isinstance(version, bool):
        raise CampaignError(f"{meta_file}: schema_version: expected a whole number, got {version!r}")
    if not isinstance(meta.get("seed", 0), int) or not isinstance(meta["controllers"], list):
        raise CampaignError(f"{meta_file}: seed must be a whole number and controllers a list")
    if version > CAMPAIGN_SCHEMA_VERSION:
        raise CampaignError(f"{meta_file}: campaign schema version {version} is newer than this sawbench "
                            f"supports ({CAMPAIGN_SCHEMA_VERSION}); upgrade sawbench")
    protocols, hashes = {}, {}
    for entry in meta["protocols"]:
        if not isinstance(entry, dict) or not {"name", "hash", "resolved"} <= set(entry):
            raise CampaignError(f"{meta_file}: each protocol entry needs name, hash and resolved")
        p = protocol_from_data(entry["resolved"], f"{meta_file} (protocol {entry['name']})")
        if p.schema_version > PROTOCOL_SCHEMA_VERSION:
            raise CampaignError(f"{meta_file}: protocol {entry['name']} is newer than this sawbench")
        protocols[entry["name"]] = p
        hashes[entry["name"]] = entry["hash"]
    try:
        columns = read_schedule(path / "schedule.csv")
    except (ValueError, UnicodeDecodeError) as exc:
        raise CampaignError(f"{path / 'schedule.csv'}: unreadable: {exc}" if not str(exc).startswith(str(path))
                            else str(exc)) from None
    campaign = Campaign(path=path, campaign_id=str(meta["campaign_id"]), protocols=protocols, protocol_hashes=hashes,
                        controllers=list(meta["controllers"]), seed=int(meta.get("seed", 0)), robot=meta.get("robot"),
                        operator=meta.get("operator"), created_at=meta["created_at"],
                        sawbench_version=meta.get("sawbench_version", ""), columns=columns)
    campaign.problems = problems_of(campaign, meta)
    if check and campaign.problems:
        raise CampaignError(f"{path}: the campaign folder was changed after it was planned; nothing was done\n"
                            + "\n".join(f"  - {p}" for p in campaign.problems))
    for problem in campaign.problems:
        warnings.warn(problem, SawbenchWarning, stacklevel=2)
    return campaign


def campaign_folder_problems(campaign) -> list[str]:
    """What in a campaign folder no longer matches what ``plan`` recorded in its campaign.yaml.

    ``campaign``: a :class:`~sawbench.campaign.Campaign` (loaded with ``check=False``) or
    its folder. One line per problem, naming the file (and the lines of ``schedule.csv``
    that differ, column by column): a protocol whose definition in campaign.yaml no longer
    gives the hash stored beside it; a ``schedule.csv`` whose sha256 is not the one
    campaign.yaml states. An empty list when everything matches. These are the problems
    :func:`~sawbench.campaign.load_campaign` refuses a folder for; a report, which loads with
    ``check=False``, shows them as warnings on its first screen. The folder is read again,
    so the answer is about the files as they are now.
    """
    if not isinstance(campaign, Campaign):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SawbenchWarning)
            campaign = load_campaign(campaign, check=False)
    return problems_of(campaign, load_yaml(campaign.path / "campaign.yaml")[0])
