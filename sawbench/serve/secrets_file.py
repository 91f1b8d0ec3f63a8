"""The secrets of ``sawbench serve`` kept in the campaign folder, so a restart changes nothing.

``.sawbench-serve.json`` (mode 0600) holds the access token and the CSRF secret. Both are
made on the first start and read on every later one: a form opened before a restart still
verifies after it, and every phone or tablet keeps its token cookie. ``serve --new-token``
replaces the token (every device must open the new address once); the CSRF secret stays.
"""
from __future__ import annotations

import json
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

from ..errors import CampaignError
from .security import new_token

SECRETS_FILE = ".sawbench-serve.json"
_MODE = 0o600


@dataclass(frozen=True)
class ServeSecrets:
    """The access token and the CSRF secret of a campaign's forms."""

    token: str
    csrf_secret: bytes


def secrets_path(campaign_dir: str | Path) -> Path:
    """Where a campaign keeps its serve secrets."""
    return Path(campaign_dir) / SECRETS_FILE


def load_secrets(campaign_dir: str | Path, *, rotate_token: bool = False) -> ServeSecrets:
    """The campaign's serve secrets, made (or, with ``rotate_token``, given a new token) and saved as needed.

    A damaged file is refused with its path rather than silently replaced (replacing it
    would lock out every device); delete it to start over.
    """
    path = secrets_path(campaign_dir)
    data: dict = {}
    if path.exists():
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
            token, secret = data.get("token"), data.get("csrf_secret")
            if not (isinstance(token, str) and token and isinstance(secret, str) and len(bytes.fromhex(secret)) >= 16):
                raise ValueError("needs a 'token' text and a 'csrf_secret' of at least 32 hex digits")
        except (OSError, ValueError) as exc:
            raise CampaignError(f"{path}: unreadable serve secrets ({exc}); delete the file to make new ones "
                                "(every device then needs the new address)") from None
    changed = False
    if not data:
        data = {"token": new_token(), "csrf_secret": secrets.token_hex(32)}
        changed = True
    if rotate_token:
        data["token"] = new_token()
        changed = True
    if changed:
        _write_private(path, data)
    else:
        _tighten(path)
    return ServeSecrets(token=data["token"], csrf_secret=bytes.fromhex(data["csrf_secret"]))


def _write_private(path: Path, data: dict) -> None:
    """Write ``data`` as JSON readable by the owner only, replacing the file in one step."""
    tmp = path.with_name(path.name + ".part")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, _MODE)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=1)
            fh.write("\n")
        os.chmod(tmp, _MODE)  # an existing .part file keeps its mode through O_CREAT
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _tighten(path: Path) -> None:
    """Make an existing secrets file private again if someone loosened its mode."""
    try:
        if path.stat().st_mode & 0o077:
            os.chmod(path, _MODE)
    except OSError:
        pass
